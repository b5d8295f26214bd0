#!/bin/sh
# A real Cleave server for the ctest integration tests (a FIXTURES_SETUP/CLEANUP pair).
#
#   server.sh start STATE_DIR CLEAVE_BIN API_KEY   start on a free port, wait for /readyz
#   server.sh stop  STATE_DIR                      stop it (SIGTERM, SIGKILL after 15 s)
#   server.sh run   STATE_DIR [--needs FILE] PROGRAM [ARGS...]
#                                                  exec PROGRAM BASE_URL ARGS... (exit 77,
#                                                  skipped, when FILE does not exist)
#
# STATE_DIR gets the store, the log (server.log), the pid and the URL.
set -eu

cmd=$1
state=$2
shift 2

case $cmd in
start)
    cleave=$1
    key=$2
    python=$(dirname "$cleave")/python
    [ -x "$cleave" ] || { echo "server.sh: $cleave not found (run make setup)" >&2; exit 1; }
    if [ -f "$state/pid" ]; then "$0" stop "$state" || true; fi
    rm -rf "$state"
    mkdir -p "$state/store"
    port=$("$python" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    url="http://127.0.0.1:$port"
    "$cleave" serve --host 127.0.0.1 --port "$port" --store "$state/store" --api-key "$key" \
        --workers 2 --log-level warning </dev/null >"$state/server.log" 2>&1 &
    pid=$!
    echo "$pid" >"$state/pid"
    # Seeding and warming take a few seconds; allow 180.
    if ! "$python" - "$url/readyz" "$pid" <<'PY'
import os, sys, time, urllib.request
url, pid = sys.argv[1], int(sys.argv[2])
deadline = time.monotonic() + 180
while time.monotonic() < deadline:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            if r.status == 200:
                sys.exit(0)
    except OSError:
        pass
    try:
        os.kill(pid, 0)
    except OSError:
        sys.exit("the server exited during start-up")
    time.sleep(0.2)
sys.exit("the server was not ready within 180 s")
PY
    then
        cat "$state/server.log" >&2
        "$0" stop "$state" || true
        exit 1
    fi
    echo "$url" >"$state/url"
    echo "server $url (pid $pid, log $state/server.log)"
    ;;
stop)
    [ -f "$state/pid" ] || { echo "no server pid in $state"; exit 0; }
    pid=$(cat "$state/pid")
    rm -f "$state/pid" "$state/url"
    if kill -0 "$pid" 2>/dev/null; then
        kill -TERM "$pid"
        i=0
        while kill -0 "$pid" 2>/dev/null && [ $i -lt 150 ]; do sleep 0.1; i=$((i + 1)); done
        if kill -0 "$pid" 2>/dev/null; then kill -KILL "$pid"; fi
    fi
    echo "server (pid $pid) stopped"
    ;;
run)
    if [ "$1" = --needs ]; then
        [ -e "$2" ] || { echo "skipped: $2 not found"; exit 77; }
        shift 2
    fi
    [ -f "$state/url" ] || { echo "server.sh: no server running in $state" >&2; exit 1; }
    program=$1
    shift
    exec "$program" "$(cat "$state/url")" "$@"
    ;;
*)
    echo "usage: server.sh start|stop|run STATE_DIR ..." >&2
    exit 2
    ;;
esac
