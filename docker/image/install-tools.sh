#!/bin/sh
# Install the tools that build and run the image without a Docker daemon (make image-tools):
# buildah (builds docker/Dockerfile with --isolation chroot), runc (runs the built image
# read-only as its non-root user) and mmdebstrap (makes the base image from Debian
# packages when no registry for base images is reachable). Debian bookworm packages, pinned
# to their upstream version; the Debian revision is left free so that a security update of
# the same version still installs. Needs root (apt-get); nothing is done when the pinned
# versions are already installed.
set -eu

PACKAGES="buildah=1.28.2+ds1-* runc=1.1.5+ds1-* mmdebstrap=1.3.5-*"

installed() { # name, version glob: whether dpkg has that package at a matching version
    version="$(dpkg-query -W -f '${Version}' "$1" 2>/dev/null)" || return 1
    # shellcheck disable=SC2254
    case "$version" in $2) return 0 ;; *) return 1 ;; esac
}

missing=""
for spec in $PACKAGES; do
    installed "${spec%%=*}" "${spec#*=}" || missing="$missing $spec"
done
if [ -z "$missing" ]; then
    echo "image-tools: buildah, runc and mmdebstrap are installed at the pinned versions"
    exit 0
fi
if [ "$(id -u)" != 0 ]; then
    echo "image-tools: installing$missing needs root (apt-get)" >&2
    exit 1
fi
echo "image-tools: apt-get install$missing"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
# shellcheck disable=SC2086
apt-get install -y -q --no-install-recommends $missing
buildah --version
runc --version | head -1
mmdebstrap --version
