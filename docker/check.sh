#!/usr/bin/env bash
# The deployment checks run by `make deploy-check` (part of `make test`), all offline:
#   1. hadolint on docker/Dockerfile (every rule, info level included);
#   2. helm lint --strict on the chart, with the default values and the scaled-out set;
#   3. helm template with each values set, validated by kubernetes-validate against the
#      Kubernetes JSON schemas it ships (strict: unknown fields are errors; a kind it has
#      no schema for is an error here too, not the tool's mere warning);
#   4. the chart refuses several replicas (or the autoscaler) on a pod-local store.
set -euo pipefail
cd "$(dirname "$0")/.."

BIN="${BIN:-.venv/bin}"
HELM="${HELM:-.tools/bin/helm}"
K8S_VERSION="${K8S_VERSION:-1.33.0}"
CHART=docker/helm/cleave
SCALED="$CHART/ci/scaled-values.yaml"

for tool in "$BIN/hadolint" "$HELM" "$BIN/kubernetes-validate"; do
    if [ ! -x "$tool" ]; then
        echo "deploy-check: $tool is missing: run \`make test-setup\`" >&2
        exit 1
    fi
done

# helm keeps its caches and config out of the user's home for these runs.
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
export HELM_CACHE_HOME="$scratch/cache" HELM_CONFIG_HOME="$scratch/config" \
    HELM_DATA_HOME="$scratch/data"

echo "== hadolint docker/Dockerfile"
"$BIN/hadolint" docker/Dockerfile

echo "== helm lint ($("$HELM" version --short))"
"$HELM" lint --strict --kube-version "$K8S_VERSION" "$CHART"
"$HELM" lint --strict --kube-version "$K8S_VERSION" "$CHART" -f "$SCALED"

validate() { # name, then helm template arguments
    local name="$1"
    shift
    echo "== helm template ($name) | kubernetes-validate -k $K8S_VERSION --strict"
    local out
    out="$("$HELM" template cleave "$CHART" --kube-version "$K8S_VERSION" "$@" \
        | "$BIN/kubernetes-validate" --strict --quiet -k "$K8S_VERSION" -)"
    if [ -n "$out" ]; then
        echo "$out" >&2
        echo "deploy-check: the $name manifests did not validate" >&2
        exit 1
    fi
    "$HELM" template cleave "$CHART" --kube-version "$K8S_VERSION" "$@" \
        | grep '^kind:' | sort | uniq -c | sed 's/^/   /'
}
validate "default values"
validate "scaled out: $SCALED" -f "$SCALED"

echo "== the chart refuses replicas on a pod-local store"
for args in "--set replicaCount=3" "--set autoscaling.enabled=true"; do
    # shellcheck disable=SC2086
    if "$HELM" template cleave "$CHART" --kube-version "$K8S_VERSION" $args >/dev/null 2>"$scratch/err"; then
        echo "deploy-check: helm template $args rendered a multi-replica local store" >&2
        exit 1
    fi
    grep -q "needs the shared S3 store" "$scratch/err" || { cat "$scratch/err" >&2; exit 1; }
    echo "   refused: $args"
done
echo "deploy-check: ok"
