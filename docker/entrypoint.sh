#!/bin/sh
# The Cleave image's entrypoint: put the baked built-ins in place, then exec `cleave serve`.
#
# Configuration is by environment (CLEAVE_HOST, CLEAVE_PORT, CLEAVE_STORE, CLEAVE_API_KEY,
# CLEAVE_WORKERS, ...: see service/cleave/api/config.py); arguments are passed on to
# `cleave serve` (e.g. `--log-level debug`), and flags override the environment.
#
# At image build time docker/bake.py generated the built-in patterns and the sample mesh
# into $CLEAVE_BAKED_DIR/store and compiled the numba kernels into $CLEAVE_BAKED_DIR/numba.
# Volumes mounted over the store or the kernel cache start empty, so:
#   * a local store (a directory or file:// URL) that holds no artifacts yet gets a copy of
#     the baked store; a store that has data is left alone (the service seeds whatever
#     built-in is missing itself), and so is a remote store (s3://...);
#   * an empty NUMBA_CACHE_DIR gets a copy of the baked kernels (the cache must be
#     writable: numba recompiles there when the node's CPU differs from the build's).
set -eu

baked="${CLEAVE_BAKED_DIR:-/opt/cleave/baked}"
store="${CLEAVE_STORE:-var/store}"

is_empty_dir() {
    # true when $1 is missing or has no entries (lost+found of a new volume ignored)
    [ ! -d "$1" ] && return 0
    for entry in "$1"/* "$1"/.[!.]*; do
        [ -e "$entry" ] || continue
        [ "${entry##*/}" = "lost+found" ] && continue
        return 1
    done
    return 0
}

case "$store" in
    file://*) store_dir="${store#file://}" ;;
    *://*) store_dir="" ;;
    *) store_dir="$store" ;;
esac

if [ -n "$store_dir" ] && [ -d "$baked/store" ] \
    && [ ! -e "$store_dir/index.jsonl" ] && is_empty_dir "$store_dir/patterns"; then
    mkdir -p "$store_dir"
    cp -R "$baked/store/." "$store_dir/"
    echo "cleave-entrypoint: store $store_dir seeded from the image's baked built-ins" >&2
fi

if [ -n "${NUMBA_CACHE_DIR:-}" ] && [ -d "$baked/numba" ] && is_empty_dir "$NUMBA_CACHE_DIR"; then
    mkdir -p "$NUMBA_CACHE_DIR"
    cp -R "$baked/numba/." "$NUMBA_CACHE_DIR/"
    echo "cleave-entrypoint: kernel cache $NUMBA_CACHE_DIR filled from the image" >&2
fi

exec cleave serve "$@"
