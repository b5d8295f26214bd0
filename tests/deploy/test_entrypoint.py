"""The image's start-up, run outside a container: the Dockerfile's bake step, its
ENTRYPOINT/CMD and its HEALTHCHECK, with the image's paths mapped into a temporary
directory and the environment the Dockerfile and the compose file set.

No Docker engine runs here, so the commands are taken from docker/Dockerfile itself (the
scripts it copies into the image are run from docker/), with the venv's interpreter in
place of the image's. The host is overridden to 127.0.0.1 and the port to a free one.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from typing import Any

import pytest
import yaml

import cleave_patterns as cp
from tests.live_server import free_port

from .conftest import BIN, DOCKER, REPO, Stage

IMAGE_VENV = "/opt/venv"
START_TIMEOUT = 300.0  # a cold kernel compile on a loaded 2-core machine


class ImageMap:
    """Image paths -> local paths: the scripts COPY'd from docker/, the venv, and the
    image's writable directories moved under ``root``."""

    def __init__(self, stage: Stage, root: Path) -> None:
        env = stage.env()
        self.prefixes: dict[str, Path] = {
            env["CLEAVE_BAKED_DIR"]: root / "baked",
            env["CLEAVE_STORE"]: root / "store",
            env["NUMBA_CACHE_DIR"]: root / "numba",
            IMAGE_VENV: REPO / ".venv",
        }
        self.files = stage.copies()

    def path(self, value: str) -> str:
        if value in self.files:
            return str(self.files[value])
        for prefix, local in sorted(self.prefixes.items(), key=lambda kv: -len(kv[0])):
            if value == prefix or value.startswith(prefix + "/"):
                return str(local) + value[len(prefix) :]
        return value

    def command(self, argv: list[str]) -> list[str]:
        out = [self.path(a) for a in argv]
        if out and out[0] == "python":
            out[0] = str(BIN / "python")
        return out


def compose_environment() -> dict[str, str]:
    """The compose service's environment with the shell unset: ``${X:-d}`` gives ``d``,
    entries without a value are left out (compose passes them through only when set)."""
    spec = yaml.safe_load((DOCKER / "compose.yaml").read_text(encoding="utf-8"))
    env = spec["services"]["cleave"]["environment"]
    out = {}
    for key, value in env.items():
        if value is None:
            continue
        out[key] = re.sub(r"\$\{[A-Z_]+:-([^}]*)\}", r"\1", str(value))
    return out


def image_environment(stage: Stage, mapping: ImageMap, port: int) -> dict[str, str]:
    """What the container's process sees: the Dockerfile's ENV, then compose's, with the
    paths mapped, then the test's overrides (loopback host, free port)."""
    base = {
        k: v
        for k, v in os.environ.items()
        if not k.startswith(("CLEAVE_", "NUMBA_", "AWS_", "PYTHON"))
    }
    env = dict(base)
    for source in (stage.env(), compose_environment()):
        for key, value in source.items():
            if key == "PATH":
                value = value.replace("$PATH", base.get("PATH", "/usr/bin:/bin"))
                value = ":".join(mapping.path(p) for p in value.split(":"))
            else:
                value = mapping.path(value)
            env[key] = value
    env["CLEAVE_HOST"] = "127.0.0.1"
    env["CLEAVE_PORT"] = str(port)
    return env


def bake_command(stage: Stage) -> tuple[dict[str, str], list[str]]:
    """The RUN that bakes the built-ins: its inline variables and its command."""
    runs = [i.args for i in stage.all("RUN") if "bake.py" in i.args]
    assert len(runs) == 1, "the runtime stage should bake the built-ins once"
    tokens = shlex.split(runs[0])
    inline = {}
    while tokens and re.fullmatch(r"[A-Z_]+=.*", tokens[0]):
        key, _, value = tokens.pop(0).partition("=")
        inline[key] = value
    return inline, tokens


def get(url: str, timeout: float = 10.0) -> tuple[int, Any]:
    with urllib.request.urlopen(url, timeout=timeout) as resp:
        return resp.status, json.loads(resp.read())


def files_under(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def edited_since(cache_file: str, since: float) -> bool:
    """Whether the module a numba cache file belongs to (``<dir>/<module>.<func>-<line>
    .py311[.n].nb[ic]``) was modified after ``since``."""
    module = Path(cache_file).name.split(".")[0]
    sources = [
        p for top in ("geometry", "patterns", "service") for p in (REPO / top).rglob(module + ".py")
    ]
    return any(p.stat().st_mtime > since for p in sources)


@pytest.mark.long  # the bake compiles every kernel into an empty cache (minutes)
def test_image_starts_and_serves_the_built_ins(runtime_stage: Stage, tmp_path: Path) -> None:
    mapping = ImageMap(runtime_stage, tmp_path)
    port = free_port()
    env = image_environment(runtime_stage, mapping, port)

    # 1. The image build's bake step (as the Dockerfile runs it, under the runtime user).
    inline, argv = bake_command(runtime_stage)
    bake_start = time.time()
    bake_env = {**env, **{k: mapping.path(v) for k, v in inline.items()}}
    baked = subprocess.run(
        mapping.command(argv), env=bake_env, capture_output=True, text=True, timeout=600
    )
    assert baked.returncode == 0, baked.stderr[-3000:]
    baked_numba = files_under(tmp_path / "baked" / "numba")
    assert any(name.endswith(".nbi") for name in baked_numba), "no kernels were cached"
    assert (tmp_path / "baked" / "store" / "index.jsonl").is_file()

    # 2. The container's command: ENTRYPOINT + CMD, in a fresh "container" (empty volumes).
    entry = runtime_stage.exec_form("ENTRYPOINT") + runtime_stage.exec_form("CMD")
    log = (tmp_path / "serve.log").open("w")
    started = time.monotonic()
    proc = subprocess.Popen(
        mapping.command(entry),
        env=env,
        cwd=tmp_path,
        stdout=log,
        stderr=subprocess.STDOUT,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = started + START_TIMEOUT
        while True:
            assert proc.poll() is None, (tmp_path / "serve.log").read_text()[-3000:]
            try:
                status, body = get(base + "/healthz", timeout=2)
                break
            except OSError:
                assert time.monotonic() < deadline, "no /healthz within the start timeout"
                time.sleep(0.25)
        start_seconds = time.monotonic() - started
        assert (status, body) == (200, {"status": "ok"})

        status, ready = get(base + "/readyz")
        assert status == 200 and ready["status"] == "ready"
        _, listing = get(base + "/v1/patterns")
        names = {p.get("name") for p in listing["patterns"]}
        assert {b.name for b in cp.BUILTINS} <= names
        _, meshes = get(base + "/v1/meshes")
        assert meshes["meshes"], "the sample mesh is not in the store"

        serve_log = (tmp_path / "serve.log").read_text()
        assert "seeded from the image's baked built-ins" in serve_log
        assert "filled from the image" in serve_log
        # The baked kernels were reused as they are: start-up compiled nothing new (but for
        # a kernel whose source was edited since the bake, as in a shared work tree).
        new = files_under(tmp_path / "numba") - baked_numba
        assert not {f for f in new if not edited_since(f, bake_start)}, "numba recompiled"

        # 3. The HEALTHCHECK command, against the running service.
        health = mapping.command(runtime_stage.exec_form("HEALTHCHECK"))
        check = subprocess.run(health, env=env, capture_output=True, text=True, timeout=30)
        assert check.returncode == 0, check.stderr
    finally:
        # `docker stop`: SIGTERM to the container's process (the entrypoint exec'd it).
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=10)
        log.close()
    # uvicorn shuts down gracefully, then re-raises the signal, which kills a process that
    # is not PID 1 (here; 143 under `docker run --init`). As a container's PID 1 the
    # re-raised signal is ignored and the status is 0 (tests/deploy/image_checks.py).
    serve_log = (tmp_path / "serve.log").read_text()
    assert proc.returncode in (0, -signal.SIGTERM), serve_log[-3000:]
    assert "Application shutdown complete" in serve_log
    print(f"image start-up to /healthz: {start_seconds:.1f} s", file=sys.stderr)

    # The healthcheck reports a stopped service as unhealthy.
    check = subprocess.run(health, env=env, capture_output=True, text=True, timeout=30)
    assert check.returncode == 1 and "unhealthy" in check.stderr


# -- the entrypoint's volume handling, with a stand-in `cleave` -----------------------------

FAKE_CLEAVE = """#!/bin/sh
echo "argv: $*"
echo "store: $CLEAVE_STORE"
"""


@pytest.fixture
def fake_image(tmp_path: Path) -> dict[str, Any]:
    """A baked dir with a store and a kernel cache, and a `cleave` that only reports."""
    baked = tmp_path / "baked"
    (baked / "store" / "patterns" / "ab").mkdir(parents=True)
    (baked / "store" / "index.jsonl").write_text("{}\n")
    (baked / "store" / "patterns" / "ab" / "pat_ab.json").write_text("{}")
    (baked / "numba" / "mod").mkdir(parents=True)
    (baked / "numba" / "mod" / "k.nbi").write_text("index")
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "cleave").write_text(FAKE_CLEAVE)
    (bin_dir / "cleave").chmod(0o755)
    env = {
        "PATH": f"{bin_dir}:/usr/bin:/bin",
        "CLEAVE_BAKED_DIR": str(baked),
        "CLEAVE_STORE": str(tmp_path / "store"),
        "NUMBA_CACHE_DIR": str(tmp_path / "numba"),
    }
    return {"root": tmp_path, "env": env}


def run_entrypoint(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(
        [str(DOCKER / "entrypoint.sh"), *args], env=env, capture_output=True, text=True, timeout=30
    )
    assert done.returncode == 0, done.stderr
    return done


def test_entrypoint_fills_empty_volumes_and_passes_arguments(fake_image: dict[str, Any]) -> None:
    root, env = fake_image["root"], fake_image["env"]
    (root / "store" / "lost+found").mkdir(parents=True)  # a new ext4 volume
    done = run_entrypoint(env, "--log-level", "debug")
    assert done.stdout.splitlines()[0] == "argv: serve --log-level debug"
    assert (root / "store" / "index.jsonl").is_file()
    assert (root / "store" / "patterns" / "ab" / "pat_ab.json").is_file()
    assert (root / "numba" / "mod" / "k.nbi").read_text() == "index"


def test_entrypoint_leaves_a_store_with_data_alone(fake_image: dict[str, Any]) -> None:
    root, env = fake_image["root"], fake_image["env"]
    (root / "store").mkdir()
    (root / "store" / "index.jsonl").write_text("mine\n")
    (root / "numba").mkdir()
    (root / "numba" / "other.nbi").write_text("x")
    run_entrypoint(env)
    assert (root / "store" / "index.jsonl").read_text() == "mine\n"
    assert not (root / "store" / "patterns").exists()
    assert files_under(root / "numba") == {"other.nbi"}


def test_entrypoint_file_url_and_remote_stores(fake_image: dict[str, Any]) -> None:
    root, env = fake_image["root"], fake_image["env"]
    run_entrypoint({**env, "CLEAVE_STORE": f"file://{root}/filestore"})
    assert (root / "filestore" / "index.jsonl").is_file()
    done = run_entrypoint({**env, "CLEAVE_STORE": "s3://bucket/prefix"})
    assert "store: s3://bucket/prefix" in done.stdout
    assert not (root / "s3:").exists() and not (root / "bucket").exists()


def test_entrypoint_without_baked_files_still_serves(fake_image: dict[str, Any]) -> None:
    root, env = fake_image["root"], fake_image["env"]
    env = {**env, "CLEAVE_BAKED_DIR": str(root / "nowhere")}
    env.pop("NUMBA_CACHE_DIR")
    done = run_entrypoint(env)
    assert done.stdout.startswith("argv: serve")
    assert not (root / "store").exists()
