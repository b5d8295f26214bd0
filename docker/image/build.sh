#!/bin/sh
# Build docker/Dockerfile without a Docker daemon (make image-build): buildah with
# --isolation chroot, into a buildah store of the repository's own (.tools/image/storage,
# so nothing outside the work tree is touched and `rm -rf .tools/image` forgets it all).
#
#   BASE   the base image; default: made from Debian packages by docker/image/base.sh
#          (BASE=python:3.11.14-slim-bookworm builds on the official one, where a
#          registry is reachable)
#   IMAGE  the name to build (default localhost/cleave:test)
#
# Layers are cached (--layers): a re-run with unchanged inputs takes seconds, a change to
# the sources reinstalls only the project, not its dependencies. When pip must trust
# another CA bundle (PIP_CERT, or `cert` in pip's configuration, as behind a TLS-
# intercepting proxy), that file is mounted into the build and named by the build argument
# PIP_CERT; it is not part of any image layer.
set -eu

REPO_ROOT="$(cd "$(dirname "$0")/../.." && pwd)"
TOOLS="${TOOLS:-$REPO_ROOT/.tools/image}"
CONTAINERS_ROOT="${CONTAINERS_ROOT:-$TOOLS/storage}"
IMAGE="${IMAGE:-localhost/cleave:test}"
export TOOLS CONTAINERS_ROOT
BIN="${BIN:-$REPO_ROOT/.venv/bin}"

for tool in buildah mmdebstrap; do
    command -v "$tool" >/dev/null 2>&1 || {
        echo "image-build: $tool is missing: run \`make image-tools\`" >&2
        exit 1
    }
done
BASE="${BASE:-$(sh "$REPO_ROOT/docker/image/base.sh")}"

cert="${PIP_CERT:-}"
if [ -z "$cert" ] && [ -x "$BIN/pip" ]; then
    cert="$("$BIN/pip" config get global.cert 2>/dev/null || true)"
fi
set --
if [ -n "$cert" ] && [ -f "$cert" ]; then
    set -- --volume "$cert:/run/cleave-build/pip-cert.pem:ro" \
        --build-arg PIP_CERT=/run/cleave-build/pip-cert.pem
    echo "image-build: pip trusts $cert (mounted into the build only)" >&2
fi

buildah() { command buildah --root "$CONTAINERS_ROOT" --runroot "$TOOLS/run" "$@"; }
bud() { # tag, then bud arguments
    tag="$1"
    shift
    buildah bud --isolation chroot --layers --format docker --pull=false \
        --build-arg BASE="$BASE" "$@" -f docker/Dockerfile -t "$tag" .
}

echo "image-build: $IMAGE on $BASE" >&2
start="$(date +%s)"
cd "$REPO_ROOT"
# The builder stage is tagged too (${IMAGE}-builder), so that the pruning below keeps its
# cached layers (the dependency install above all); the second bud reuses them.
bud "$IMAGE-builder" --target builder "$@"
bud "$IMAGE" "$@"
echo "image-build: built $IMAGE in $(($(date +%s) - start)) s" >&2

# Forget the layers no tagged image builds on (an earlier build's, after a source
# change): otherwise every rebuild would keep another copy of the virtualenv. Repeated,
# since removing an untagged leaf can leave its parent one.
n=0
while [ "$n" -lt 100 ] && [ -n "$(buildah rmi --prune 2>/dev/null)" ]; do n=$((n + 1)); done
echo "image-build: store $(du -sh "$CONTAINERS_ROOT" | cut -f1) ($n pruning rounds)" >&2
