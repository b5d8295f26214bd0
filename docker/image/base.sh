#!/bin/sh
# Make the image's base from Debian packages (mmdebstrap), for building docker/Dockerfile
# where no registry for base images is reachable: `BASE=$(sh docker/image/base.sh)`.
#
# The official base (python:3.11.x-slim-bookworm) gives the Dockerfile a Python 3.11 with
# venv and pip as /usr/local/bin/python, CA certificates, and PATH and LANG set; this base
# gives the same from Debian bookworm's packages (python3.11 3.11.2, python3.11-venv with
# the bundled pip wheel for ensurepip, ca-certificates, netbase, tzdata; documentation and
# translations left out, as in the slim image), /usr/local/bin/python and python3 linking
# to /usr/bin/python3.11. The root file system is cached as a tarball in
# .tools/image/base-<key>.tar, keyed by this file's content (edit it and the base is made
# anew); the image, localhost/cleave-base:<key>, is imported from it into the buildah
# store (CONTAINERS_ROOT) when missing. Prints the image's name on stdout.
set -eu

REPO_ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
TOOLS="${TOOLS:-$REPO_ROOT/.tools/image}"
CONTAINERS_ROOT="${CONTAINERS_ROOT:-$TOOLS/storage}"
MIRROR="${DEBIAN_MIRROR:-http://deb.debian.org/debian}"
SECURITY="${DEBIAN_SECURITY_MIRROR:-http://deb.debian.org/debian-security}"
PACKAGES="python3.11,python3.11-venv,ca-certificates,netbase,tzdata"

key="$(sha256sum "$0" | cut -c1-12)"
tarball="$TOOLS/base-bookworm-$key.tar"
image="localhost/cleave-base:bookworm-$key"
buildah() { command buildah --root "$CONTAINERS_ROOT" --runroot "$TOOLS/run" "$@"; }

mkdir -p "$TOOLS"
if [ -s "$tarball" ]; then
    echo "base: reusing $tarball" >&2
else
    echo "base: mmdebstrap bookworm ($PACKAGES) into $tarball" >&2
    start="$(date +%s)"
    mmdebstrap --variant=minbase --include="$PACKAGES" --mode=root --format=tar \
        --dpkgopt='path-exclude=/usr/share/doc/*' \
        --dpkgopt='path-include=/usr/share/doc/*/copyright' \
        --dpkgopt='path-exclude=/usr/share/man/*' \
        --dpkgopt='path-exclude=/usr/share/info/*' \
        --dpkgopt='path-exclude=/usr/share/locale/*' \
        --customize-hook='ln -s /usr/bin/python3.11 "$1/usr/local/bin/python"' \
        --customize-hook='ln -s /usr/bin/python3.11 "$1/usr/local/bin/python3"' \
        --customize-hook='chroot "$1" python -m venv --help >/dev/null' \
        bookworm "$tarball.part" \
        "deb $MIRROR bookworm main" \
        "deb $MIRROR bookworm-updates main" \
        "deb $SECURITY bookworm-security main" >&2
    mv "$tarball.part" "$tarball"
    echo "base: made in $(($(date +%s) - start)) s ($(du -h "$tarball" | cut -f1))" >&2
fi

if buildah inspect --type image "$image" >/dev/null 2>&1; then
    echo "base: $image is in the store" >&2
else
    ctr="$(buildah from scratch)"
    trap 'buildah rm "$ctr" >/dev/null 2>&1 || true' EXIT
    buildah add "$ctr" "$tarball" / >/dev/null
    buildah config \
        --env PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
        --env LANG=C.UTF-8 \
        --cmd python3 \
        --label org.opencontainers.image.description="Debian bookworm with Python 3.11 (mmdebstrap), for docker/Dockerfile" \
        "$ctr"
    buildah commit --quiet --format docker "$ctr" "$image" >/dev/null
    echo "base: imported $image" >&2
fi
echo "$image"
