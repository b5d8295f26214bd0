#!/bin/sh
# Set-up step (run by `make test-setup`, never by CMake): install the C++ client's build
# dependencies (libcurl headers, nlohmann/json) from Debian packages into
# <repo>/.tools/debian, without root and without touching the system:
#
#   clients/cpp/scripts/fetch-deps.sh [PREFIX]      (default: <repo>/.tools/debian)
#
# PREFIX/usr is then an ordinary install prefix: configure with
# -DCMAKE_PREFIX_PATH=PREFIX/usr and CMake's own find_package(CURL) (FindCURL) and
# find_package(nlohmann_json) (the package's nlohmann_jsonConfig.cmake) find them there.
#
# A package is skipped when its header is already installed system-wide or in PREFIX.
# Otherwise `apt-get download` fetches the pinned version and `dpkg -x` unpacks it into
# PREFIX. The build links the system's libcurl.so.4 (package libcurl4, already installed):
# the unpacked development link libcurl.so is pointed at it and the static libcurl.a
# removed, so nothing links curl's static archive (whose own dependencies are not here).
# Only curl's headers come from libcurl4-openssl-dev, so the dev package must be the same
# upstream release (7.88.1). Tried in order: the installed libcurl4's exact version, the
# pinned version below, then (same upstream release only) whatever apt offers now, since
# Debian's mirror drops superseded security revisions.
#
# If apt's package lists are too old to know the version, `apt-get update` is run when we
# are root; as a last resort (root only) `apt-get install` installs the package
# system-wide. Environment: CLEAVE_DEPS_OFFLINE=1 fails instead of downloading.
set -eu

CURL_DEV_PIN=7.88.1-10+deb12u15
JSON_DEV_PIN=3.11.2-2

here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../../.." && pwd)
prefix=${1:-$repo/.tools/debian}
multiarch=$( (dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || gcc -print-multiarch 2>/dev/null) || echo x86_64-linux-gnu)

say() { echo "fetch-deps: $*" >&2; }

is_root() { [ "$(id -u)" = 0 ]; }

have_header() {  # have_header RELATIVE_PATH...: found system-wide or in the prefix
    for rel in "$@"; do
        for dir in /usr/include "/usr/include/$multiarch" "$prefix/usr/include" "$prefix/usr/include/$multiarch"; do
            [ -f "$dir/$rel" ] && return 0
        done
    done
    return 1
}

upstream() { echo "$1" | sed -e 's/^[0-9]*://' -e 's/-[^-]*$//'; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
trap 'exit 130' INT TERM

download() {  # download PACKAGE VERSION: the .deb into $tmp, or fail
    (cd "$tmp" && apt-get download -q "$1=$2" >/dev/null 2>"$tmp/apt.err") || return 1
    ls "$tmp/$1"_*.deb >/dev/null 2>&1
}

fetch() {  # fetch PACKAGE VERSION...: download the first version apt has and unpack it
    pkg=$1; shift
    if [ "${CLEAVE_DEPS_OFFLINE:-0}" = 1 ]; then
        say "$pkg is missing and CLEAVE_DEPS_OFFLINE=1"; return 1
    fi
    for attempt in first updated; do
        for version in "$@"; do
            [ -n "$version" ] || continue
            if download "$pkg" "$version"; then
                mkdir -p "$prefix"
                dpkg -x "$tmp/$pkg"_*.deb "$prefix"
                echo "$pkg $version" >>"$prefix/.cleave-packages"
                rm -f "$tmp/$pkg"_*.deb
                say "unpacked $pkg $version into $prefix"
                return 0
            fi
        done
        if [ "$attempt" = first ] && is_root; then
            say "apt does not know $pkg ($*); running apt-get update"
            apt-get update -q >/dev/null || break
        else
            break
        fi
    done
    cat "$tmp/apt.err" >&2 2>/dev/null || true
    if is_root; then
        say "apt-get download failed; installing $pkg system-wide with apt-get install"
        DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "$pkg"
        return 0
    fi
    say "cannot download $pkg (tried: $*); install it (apt-get install $pkg) and retry"
    return 1
}

# libcurl: headers of the release matching the installed runtime library.
if ! have_header curl/curl.h; then
    installed=$(dpkg-query -W -f='${Version}' libcurl4 2>/dev/null || true)
    if [ -z "$installed" ]; then
        say "libcurl4 (the runtime library) is not installed"; exit 1
    fi
    candidates="$installed"
    [ "$(upstream "$CURL_DEV_PIN")" = "$(upstream "$installed")" ] && candidates="$candidates $CURL_DEV_PIN"
    offered=$(apt-cache policy libcurl4-openssl-dev 2>/dev/null | sed -n 's/^ *Candidate: *//p')
    if [ -n "$offered" ] && [ "$offered" != "(none)" ] && [ "$(upstream "$offered")" = "$(upstream "$installed")" ]; then
        candidates="$candidates $offered"
    fi
    # shellcheck disable=SC2086
    fetch libcurl4-openssl-dev $candidates
fi

# nlohmann/json: header-only.
if ! have_header nlohmann/json.hpp; then
    fetch nlohmann-json3-dev "$JSON_DEV_PIN"
fi

# The unpacked libcurl.so is a relative link to the runtime library, which lives in the
# system's lib directory, not in PREFIX: point it there (every run, so an older tree is
# repaired too) and drop the static archive.
devlib="$prefix/usr/lib/$multiarch"
if [ -e "$devlib/libcurl.a" ] || [ -L "$devlib/libcurl.so" ]; then
    runtime=
    for dir in "/usr/lib/$multiarch" "/lib/$multiarch" /usr/lib /lib; do
        if [ -e "$dir/libcurl.so.4" ]; then runtime=$(readlink -f "$dir/libcurl.so.4"); break; fi
    done
    if [ -z "$runtime" ]; then
        say "libcurl.so.4 (package libcurl4) not found"; exit 1
    fi
    if [ "$(readlink "$devlib/libcurl.so" 2>/dev/null)" != "$runtime" ]; then
        ln -sf "$runtime" "$devlib/libcurl.so"
        say "$devlib/libcurl.so -> $runtime"
    fi
    rm -f "$devlib/libcurl.a"
fi
