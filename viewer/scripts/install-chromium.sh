#!/bin/sh
# Set-up step (run by `make test-setup` through mk/viewer.mk): Debian's Chromium for the
# viewer's browser tests (tests/viewer), installed with apt-get when /usr/bin/chromium is
# missing. Playwright drives this binary (executable_path); no browser is ever downloaded.
#
# The pinned version is tried first; Debian ships Chromium through its security archive,
# which keeps only the newest revision, so when the pin is gone the current package is
# installed instead (and named). Needs root (CI and the development machines run as root);
# otherwise it says what to run. CHROMIUM overrides the binary's path.
set -eu

CHROMIUM_PIN=156.0.8078.149-1~deb12u1
CHROMIUM="${CHROMIUM:-/usr/bin/chromium}"

say() { echo "install-chromium: $*" >&2; }

if [ -x "$CHROMIUM" ]; then
    exit 0
fi
if [ "$(id -u)" != 0 ]; then
    say "$CHROMIUM is missing; run as root: apt-get install -y chromium (Debian)"
    exit 1
fi
if ! command -v apt-get >/dev/null 2>&1; then
    say "$CHROMIUM is missing and this is not a Debian system: install Chromium there"
    exit 1
fi
export DEBIAN_FRONTEND=noninteractive
if ! apt-cache show "chromium=$CHROMIUM_PIN" >/dev/null 2>&1; then
    apt-get update -qq
fi
if apt-cache show "chromium=$CHROMIUM_PIN" >/dev/null 2>&1; then
    say "installing chromium $CHROMIUM_PIN"
    apt-get install -y -qq --no-install-recommends "chromium=$CHROMIUM_PIN"
else
    say "chromium $CHROMIUM_PIN is no longer offered; installing the current package"
    apt-get install -y -qq --no-install-recommends chromium
fi
"$CHROMIUM" --version
