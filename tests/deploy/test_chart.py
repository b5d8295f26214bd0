"""The Helm chart (docker/helm/cleave): helm lint, then the rendered manifests (default
values, the scaled-out set and variations) validated against the Kubernetes schemas that
kubernetes-validate ships (offline, strict) and checked for what the service needs."""

from __future__ import annotations

import base64
import os
import subprocess
from dataclasses import fields
from pathlib import Path
from typing import Any

import kubernetes_validate
import pytest
import yaml

from cleave.api.config import Settings

from .conftest import CHART, HELM, K8S_VERSION, Stage, tool

SCALED = CHART / "ci" / "scaled-values.yaml"
STANDARD_LABELS = (
    "app.kubernetes.io/name",
    "app.kubernetes.io/instance",
    "app.kubernetes.io/version",
    "app.kubernetes.io/managed-by",
    "app.kubernetes.io/part-of",
    "helm.sh/chart",
)


@pytest.fixture(scope="module")
def helm_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """helm's caches and config in a scratch directory (nothing in the home)."""
    home = tmp_path_factory.mktemp("helm")
    return {
        **os.environ,
        "HELM_CACHE_HOME": str(home / "cache"),
        "HELM_CONFIG_HOME": str(home / "config"),
        "HELM_DATA_HOME": str(home / "data"),
    }


def helm(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(tool(HELM)), *args], env=env, capture_output=True, text=True, timeout=120
    )


def render(env: dict[str, str], *args: str) -> dict[str, dict[str, Any]]:
    """``helm template`` -> {kind: object} (one object per kind here), every object
    validated against the Kubernetes schema of its kind."""
    done = helm(env, "template", "cleave", str(CHART), "--kube-version", K8S_VERSION, *args)
    assert done.returncode == 0, done.stderr
    out: dict[str, dict[str, Any]] = {}
    for doc in yaml.safe_load_all(done.stdout):
        if not doc:
            continue
        # raises on a schema violation; strict: unknown fields are errors; a kind without
        # a schema raises SchemaNotFoundError instead of passing
        kubernetes_validate.validate(doc, K8S_VERSION, strict=True)
        assert doc["kind"] not in out, f"two {doc['kind']} objects"
        out[doc["kind"]] = doc
    return out


def refused(env: dict[str, str], *args: str) -> str:
    done = helm(env, "template", "cleave", str(CHART), "--kube-version", K8S_VERSION, *args)
    assert done.returncode != 0, f"helm template {' '.join(args)} rendered"
    return done.stderr


def container(objs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    spec = objs["Deployment"]["spec"]["template"]["spec"]
    assert len(spec["containers"]) == 1
    return dict(spec["containers"][0])


def env_of(objs: dict[str, dict[str, Any]]) -> dict[str, Any]:
    return {e["name"]: e for e in container(objs).get("env", [])}


@pytest.fixture(scope="module")
def default(helm_env: dict[str, str]) -> dict[str, dict[str, Any]]:
    return render(helm_env)


@pytest.fixture(scope="module")
def scaled(helm_env: dict[str, str]) -> dict[str, dict[str, Any]]:
    return render(helm_env, "-f", str(SCALED))


@pytest.mark.parametrize("values", [None, SCALED], ids=["default", "scaled"])
def test_helm_lint_strict(helm_env: dict[str, str], values: Path | None) -> None:
    args = ["-f", str(values)] if values else []
    done = helm(helm_env, "lint", "--strict", "--kube-version", K8S_VERSION, str(CHART), *args)
    assert done.returncode == 0, done.stdout + done.stderr


def test_default_is_one_replica_on_a_local_store(
    default: dict[str, dict[str, Any]], runtime_stage: Stage
) -> None:
    assert set(default) == {
        "ServiceAccount",
        "ConfigMap",
        "Service",
        "Deployment",
        "PodDisruptionBudget",
    }
    deployment = default["Deployment"]["spec"]
    assert deployment["replicas"] == 1
    data = default["ConfigMap"]["data"]
    image_env = runtime_stage.env()
    assert data["CLEAVE_STORE"] == image_env["CLEAVE_STORE"]
    volumes = {v["name"]: v for v in deployment["template"]["spec"]["volumes"]}
    assert "emptyDir" in volumes["store"]
    mounts = {m["name"]: m["mountPath"] for m in container(default)["volumeMounts"]}
    assert mounts["store"] == image_env["CLEAVE_STORE"]
    assert mounts["numba-cache"] == image_env["NUMBA_CACHE_DIR"]
    assert env_of(default)["NUMBA_CACHE_DIR"]["value"] == image_env["NUMBA_CACHE_DIR"]
    assert "CLEAVE_API_KEY" not in env_of(default)


def test_settings_are_real_service_settings(
    default: dict[str, dict[str, Any]], scaled: dict[str, dict[str, Any]]
) -> None:
    known = {f"CLEAVE_{f.name.upper()}" for f in fields(Settings)}
    for objs in (default, scaled):
        data = objs["ConfigMap"]["data"]
        assert set(data) <= known, set(data) - known
        settings = Settings.from_env(data)  # every value parses as its setting's type
        assert settings.host == "0.0.0.0"
        assert settings.port == container(objs)["ports"][0]["containerPort"]
    assert Settings.from_env(default["ConfigMap"]["data"]).max_body_bytes == 64 * 1024 * 1024


def test_values_schema_lists_the_open_settings() -> None:
    import json

    schema = json.loads((CHART / "values.schema.json").read_text(encoding="utf-8"))
    allowed = set(schema["properties"]["settings"]["propertyNames"]["enum"])
    chart_set = {"host", "port", "store", "api_key"}
    expected = {
        f.name for f in fields(Settings) if f.name not in chart_set and not f.name.startswith("s3_")
    }
    assert allowed == expected, "values.schema.json settings: keep in step with config.py"


def test_labels_probes_resources_security(
    default: dict[str, dict[str, Any]], scaled: dict[str, dict[str, Any]], runtime_stage: Stage
) -> None:
    for objs in (default, scaled):
        for kind, obj in objs.items():
            labels = obj["metadata"]["labels"]
            for label in STANDARD_LABELS:
                assert labels.get(label), f"{kind} has no {label}"
        pod = objs["Deployment"]["spec"]["template"]
        selector = objs["Deployment"]["spec"]["selector"]["matchLabels"]
        assert selector.items() <= pod["metadata"]["labels"].items()
        assert objs["Service"]["spec"]["selector"] == selector
        assert objs["PodDisruptionBudget"]["spec"]["selector"]["matchLabels"] == selector

        c = container(objs)
        assert c["readinessProbe"]["httpGet"]["path"] == "/readyz"
        assert c["livenessProbe"]["httpGet"]["path"] == "/healthz"
        assert c["startupProbe"]["httpGet"]["path"] == "/healthz"
        assert c["ports"][0]["name"] == "http"
        assert {"cpu", "memory"} <= set(c["resources"]["requests"])
        assert c["securityContext"]["readOnlyRootFilesystem"] is True
        assert c["securityContext"]["allowPrivilegeEscalation"] is False
        pod_sc = pod["spec"]["securityContext"]
        assert pod_sc["runAsNonRoot"] is True
        uid = next(a.args for a in runtime_stage.all("ARG") if a.args.startswith("CLEAVE_UID"))
        assert pod_sc["runAsUser"] == int(uid.split("=")[1]), "the image's user"
        assert objs["Service"]["spec"]["ports"][0]["targetPort"] == "http"


def test_scaled_out_uses_s3_and_the_autoscaler(scaled: dict[str, dict[str, Any]]) -> None:
    assert {"HorizontalPodAutoscaler", "Secret"} <= set(scaled)
    deployment = scaled["Deployment"]["spec"]
    assert "replicas" not in deployment, "the HPA owns the replica count"
    hpa = scaled["HorizontalPodAutoscaler"]["spec"]
    assert hpa["scaleTargetRef"]["name"] == scaled["Deployment"]["metadata"]["name"]
    assert (hpa["minReplicas"], hpa["maxReplicas"]) == (3, 10)
    (metric,) = hpa["metrics"]
    assert metric["resource"]["name"] == "cpu"
    assert metric["resource"]["target"] == {"type": "Utilization", "averageUtilization": 65}

    data = scaled["ConfigMap"]["data"]
    assert data["CLEAVE_STORE"] == "s3://cleave-artifacts/prod"
    assert data["CLEAVE_S3_ENDPOINT"] == "http://minio.storage.svc:9000"
    assert data["CLEAVE_S3_REGION"] == "eu-west-1"
    volumes = {v["name"] for v in deployment["template"]["spec"]["volumes"]}
    assert "store" not in volumes, "no pod-local store when the store is shared"

    secret = scaled["Secret"]
    secret_data = {k: base64.b64decode(v).decode() for k, v in secret["data"].items()}
    assert secret_data == {
        "api-key": "example-api-key",
        "AWS_ACCESS_KEY_ID": "example-access-key",
        "AWS_SECRET_ACCESS_KEY": "example-secret-key",
    }
    env = env_of(scaled)
    for name, key in (
        ("CLEAVE_API_KEY", "api-key"),
        ("AWS_ACCESS_KEY_ID", "AWS_ACCESS_KEY_ID"),
        ("AWS_SECRET_ACCESS_KEY", "AWS_SECRET_ACCESS_KEY"),
    ):
        ref = env[name]["valueFrom"]["secretKeyRef"]
        assert ref == {"name": secret["metadata"]["name"], "key": key}
    assert scaled["PodDisruptionBudget"]["spec"] == {
        "minAvailable": 2,
        "selector": scaled["PodDisruptionBudget"]["spec"]["selector"],
    }
    # A configuration change rolls the pods.
    annotations = deployment["template"]["metadata"]["annotations"]
    assert {"checksum/config", "checksum/secret"} <= set(annotations)


def test_replicas_without_s3_are_refused(helm_env: dict[str, str]) -> None:
    for args in (["--set", "replicaCount=2"], ["--set", "autoscaling.enabled=true"]):
        err = refused(helm_env, *args)
        assert "needs the shared S3 store" in err and "store.type=s3" in err
    assert "store.s3.bucket" in refused(helm_env, "--set", "store.type=s3")
    assert "go together" in refused(
        helm_env, "--set", "store.type=s3,store.s3.bucket=b,store.s3.accessKeyId=x"
    )
    # the values schema catches typos in the settings and the store type
    assert "wokers" in refused(helm_env, "--set", "settings.wokers=4")
    assert "/store/type" in refused(helm_env, "--set", "store.type=nfs")


def test_existing_secrets_and_instance_roles(helm_env: dict[str, str]) -> None:
    objs = render(
        helm_env,
        "--set",
        "replicaCount=2,store.type=s3,store.s3.bucket=b,store.s3.prefix=,"
        "store.s3.existingSecret=aws-creds,apiKey.existingSecret=cleave-key",
    )
    assert "Secret" not in objs
    assert objs["ConfigMap"]["data"]["CLEAVE_STORE"] == "s3://b"
    assert objs["Deployment"]["spec"]["replicas"] == 2
    env = env_of(objs)
    assert env["AWS_ACCESS_KEY_ID"]["valueFrom"]["secretKeyRef"]["name"] == "aws-creds"
    assert env["CLEAVE_API_KEY"]["valueFrom"]["secretKeyRef"] == {
        "name": "cleave-key",
        "key": "api-key",
    }
    # No credentials at all: the pod's own identity (IRSA, instance role) is used.
    objs = render(helm_env, "--set", "replicaCount=2,store.type=s3,store.s3.bucket=b")
    assert "AWS_ACCESS_KEY_ID" not in env_of(objs) and "Secret" not in objs


def test_persistent_local_store(helm_env: dict[str, str]) -> None:
    objs = render(helm_env, "--set", "store.local.persistence.enabled=true")
    pvc = objs["PersistentVolumeClaim"]
    assert pvc["spec"]["accessModes"] == ["ReadWriteOnce"]
    deployment = objs["Deployment"]["spec"]
    assert deployment["strategy"] == {"type": "Recreate"}, "RWO: the old pod must go first"
    volumes = {v["name"]: v for v in deployment["template"]["spec"]["volumes"]}
    assert volumes["store"]["persistentVolumeClaim"]["claimName"] == pvc["metadata"]["name"]
