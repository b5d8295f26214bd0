#!/bin/sh
# Build the MinIO server the S3 store tests run against (tests/store), once.
#
# The binary goes to <repo>/.tools/bin/minio (gitignored) and is reused when present:
# the build from the Go module proxy takes several minutes. Needs Go (>= 1.24).
# Override the version with MINIO_VERSION, the destination with TOOLS_BIN.
set -eu

MINIO_VERSION="${MINIO_VERSION:-v0.0.0-20260212201848-7aac2a2c5b7c}"
REPO_ROOT="$(cd "$(dirname "$0")/.." && pwd)"
TOOLS_BIN="${TOOLS_BIN:-$REPO_ROOT/.tools/bin}"

if [ -x "$TOOLS_BIN/minio" ]; then
    echo "minio: reusing $TOOLS_BIN/minio"
    exit 0
fi
if ! command -v go >/dev/null 2>&1; then
    echo "minio: Go is not installed; install Go (https://go.dev/dl/) and re-run make test-setup" >&2
    exit 1
fi
mkdir -p "$TOOLS_BIN"
echo "minio: building github.com/minio/minio@$MINIO_VERSION into $TOOLS_BIN (takes several minutes)"
GOBIN="$TOOLS_BIN" go install "github.com/minio/minio@$MINIO_VERSION"
"$TOOLS_BIN/minio" --version
