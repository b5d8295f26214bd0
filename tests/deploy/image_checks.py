"""The built image, run as a container: ``make image-test`` (not part of the default pytest
run: the file has no ``test_`` prefix, so only an explicit path collects it).

``make image-build`` builds docker/Dockerfile with buildah (no Docker daemon) into the
store under .tools/image; here the image's root file system is mounted (``buildah from`` +
``buildah mount``) and run with runc as ``docker run`` would run it: the image's
entrypoint, command, environment, user and working directory, a read-only root, no
capabilities, ``no-new-privileges``, a tmpfs on /tmp, and two host directories as the
volumes (store and kernel cache, owned by the image's user as a new named volume would
be). The container shares the host's network namespace (``--network host``), so the host
is set to 127.0.0.1 and the port to a free one.

The checks: non-root, read-only root, ``/healthz`` and the image's HEALTHCHECK, the
README's ``curl`` (the sample mesh fractured with a built-in pattern, as a GLB), the
exit status of ``docker stop`` (SIGTERM to the service as PID 1), and a second container
on the same volumes that serves the stored result byte-identical and leaves the store
as it found it (no re-seeding).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import struct
import subprocess
import time
import urllib.error
import urllib.request
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from tests.live_server import free_port

from .conftest import REPO

IMAGE = os.environ.get("CLEAVE_IMAGE", "localhost/cleave:test")
TOOLS = Path(os.environ.get("TOOLS", REPO / ".tools" / "image"))
CONTAINERS_ROOT = Path(os.environ.get("CONTAINERS_ROOT", TOOLS / "storage"))
START_TIMEOUT = 300.0  # a cold kernel compile (another CPU than the build's), 2 loaded cores
STOP_TIMEOUT = 60.0


def buildah(*args: str, timeout: float = 120) -> str:
    done = subprocess.run(
        ["buildah", "--root", str(CONTAINERS_ROOT), "--runroot", str(TOOLS / "run"), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    assert done.returncode == 0, f"buildah {' '.join(args)}: {done.stderr}"
    return done.stdout.strip()


@dataclass(frozen=True)
class Image:
    rootfs: Path
    config: dict[str, Any]  # the OCI image config (Env, Entrypoint, Cmd, User, ...)
    healthcheck: list[str]  # the Docker HEALTHCHECK test, e.g. ["CMD", "python", ...]

    @property
    def uid_gid(self) -> tuple[int, int]:
        uid, _, gid = str(self.config["User"]).partition(":")
        return int(uid), int(gid or uid)

    def env(self) -> dict[str, str]:
        return dict(e.split("=", 1) for e in self.config["Env"])

    def home(self) -> str:
        """The image user's home from the image's /etc/passwd (Docker sets HOME so)."""
        uid = str(self.uid_gid[0])
        for line in (self.rootfs / "etc" / "passwd").read_text().splitlines():
            fields = line.split(":")
            if len(fields) > 5 and fields[2] == uid:
                return fields[5]
        return "/"


@pytest.fixture(scope="module")
def image() -> Iterator[Image]:
    for tool in ("buildah", "runc"):
        if subprocess.run(["which", tool], capture_output=True).returncode != 0:
            pytest.fail(f"{tool} is missing: run `make image-tools`")
    try:
        info = json.loads(buildah("inspect", "--type", "image", IMAGE))
    except AssertionError as exc:
        pytest.fail(f"{IMAGE} is not built: run `make image-build` ({exc})")
    container = buildah("from", "--pull=false", IMAGE)
    try:
        rootfs = Path(buildah("mount", container))
        health = info.get("Docker", {}).get("config", {}).get("Healthcheck") or {}
        yield Image(rootfs, info["OCIv1"]["config"], list(health.get("Test", [])))
    finally:
        buildah("umount", container)
        buildah("rm", container)


class Container:
    """One ``docker run`` of the image: a runc bundle over the mounted root file system.
    ``name`` is also its cgroup's: unique per test process, so two runs do not collide."""

    def __init__(self, image: Image, name: str, work: Path, volumes: dict[str, Path]) -> None:
        self.image, self.name, self.work = image, name, work
        self.port = free_port()
        self.state = work / "runc"
        self.bundle = work / f"bundle-{name}"
        self.bundle.mkdir(parents=True)
        self.log_path = work / f"{name}.log"
        self.proc: subprocess.Popen[bytes] | None = None
        self._write_config(volumes)

    def runc(self, *args: str) -> list[str]:
        return ["runc", "--root", str(self.state), *args]

    def _write_config(self, volumes: dict[str, Path]) -> None:
        subprocess.run(self.runc("spec", "--bundle", str(self.bundle)), check=True)
        path = self.bundle / "config.json"
        spec = json.loads(path.read_text())
        uid, gid = self.image.uid_gid
        env = {
            **self.image.env(),
            "HOME": self.image.home(),
            "HOSTNAME": self.name,
            "CLEAVE_HOST": "127.0.0.1",
            "CLEAVE_PORT": str(self.port),
        }
        config = self.image.config
        spec["process"].update(
            terminal=False,
            user={"uid": uid, "gid": gid},
            args=list(config.get("Entrypoint") or []) + list(config.get("Cmd") or []),
            env=[f"{k}={v}" for k, v in env.items()],
            cwd=config.get("WorkingDir") or "/",
            capabilities={k: [] for k in ("bounding", "effective", "permitted", "ambient")},
            noNewPrivileges=True,
        )
        spec["root"] = {"path": str(self.image.rootfs), "readonly": True}
        spec["hostname"] = self.name
        spec["mounts"] += [
            {"destination": "/tmp", "type": "tmpfs", "source": "tmpfs",
             "options": ["nosuid", "nodev", "mode=1777", "size=256m"]},
        ] + [
            {"destination": dest, "type": "bind", "source": str(src),
             "options": ["rbind", "rw"]}
            for dest, src in volumes.items()
        ]  # fmt: skip
        # --network host: no network namespace of its own
        namespaces = spec["linux"]["namespaces"]
        spec["linux"]["namespaces"] = [n for n in namespaces if n["type"] != "network"]
        path.write_text(json.dumps(spec, indent=1))

    @property
    def base(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def log(self) -> str:
        return self.log_path.read_text(errors="replace")

    def start(self) -> float:
        """``docker run``; returns the seconds until ``/healthz`` answered 200."""
        started = time.monotonic()
        with self.log_path.open("wb") as log:
            self.proc = subprocess.Popen(
                self.runc("run", "--bundle", str(self.bundle), self.name),
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
            )
        while True:
            assert self.proc.poll() is None, f"the container exited:\n{self.log()[-3000:]}"
            try:
                status, body, _ = get(self.base + "/healthz", timeout=2)
            except OSError:
                assert time.monotonic() - started < START_TIMEOUT, "no /healthz in time"
                time.sleep(0.25)
                continue
            assert (status, json.loads(body)) == (200, {"status": "ok"})
            return time.monotonic() - started

    def exec(self, *argv: str) -> subprocess.CompletedProcess[str]:
        """``docker exec`` (the container's user, environment and working directory)."""
        return subprocess.run(
            self.runc("exec", self.name, *argv), capture_output=True, text=True, timeout=60
        )

    def stop(self) -> int:
        """``docker stop``: SIGTERM to the container's PID 1, then its exit status."""
        assert self.proc is not None
        subprocess.run(self.runc("kill", self.name, "TERM"), check=True, timeout=30)
        try:
            return self.proc.wait(timeout=STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            self.remove()
            raise AssertionError(f"still running {STOP_TIMEOUT} s after SIGTERM") from None

    def remove(self) -> None:
        """``docker rm -f``: kill whatever is left and delete the container."""
        if self.proc is not None and self.proc.poll() is None:
            subprocess.run(self.runc("kill", self.name, "KILL"), timeout=30)
            self.proc.wait(timeout=30)
        subprocess.run(self.runc("delete", "--force", self.name), capture_output=True, timeout=30)


def get(url: str, timeout: float = 30) -> tuple[int, bytes, dict[str, str]]:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as resp:
            return resp.status, resp.read(), dict(resp.headers)
    except urllib.error.HTTPError as err:
        return err.code, err.read(), dict(err.headers)


def readme_curl(port: int) -> list[str]:
    """The README's fracture ``curl`` (its ```sh block), aimed at ``port``."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```sh\n(.*?)```", readme, re.DOTALL)
    found = [b for b in blocks if re.search(r"^curl .*/v1/meshes/sample/fracture", b, re.M)]
    assert len(found) == 1, "the README should have one fracture curl example"
    argv = shlex.split(found[0].replace("\\\n", " "))
    assert argv[0] == "curl", argv
    return [a.replace("127.0.0.1:8000", f"127.0.0.1:{port}") for a in argv]


def glb_nodes(data: bytes) -> int:
    """The node count of a GLB, after checking its header and JSON chunk."""
    magic, version, length = struct.unpack_from("<4sII", data)
    assert (magic, version, length) == (b"glTF", 2, len(data))
    chunk_length, chunk_type = struct.unpack_from("<II", data, 12)
    assert chunk_type == 0x4E4F534A  # JSON
    return len(json.loads(data[20 : 20 + chunk_length])["nodes"])


@pytest.fixture(scope="module")
def volumes(image: Image, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """Host directories for the image's store and kernel cache, owned by its user."""
    root = tmp_path_factory.mktemp("volumes")
    env = image.env()
    out = {}
    for key in ("CLEAVE_STORE", "NUMBA_CACHE_DIR"):
        path = root / key.lower()
        path.mkdir()
        os.chown(path, *image.uid_gid)
        out[env[key]] = path
    return out


@pytest.fixture(scope="module")
def first(
    image: Image, volumes: dict[str, Path], tmp_path_factory: pytest.TempPathFactory
) -> Iterator[Container]:
    container = Container(
        image, f"cleave-first-{os.getpid()}", tmp_path_factory.mktemp("first"), volumes
    )
    try:
        seconds = container.start()
        print(f"\nfirst start (empty volumes) to /healthz: {seconds:.1f} s")
        yield container
    finally:
        container.remove()


def test_the_image_runs_as_its_non_root_user(image: Image, first: Container) -> None:
    uid, gid = image.uid_gid
    assert uid != 0 and gid != 0
    done = first.exec("id", "-u")
    assert done.returncode == 0 and done.stdout.strip() == str(uid), done.stderr
    # The entrypoint exec'd the service: it is PID 1 (what `docker stop` signals).
    done = first.exec("cat", "/proc/1/cmdline")
    assert done.stdout.split("\0")[1:3] == ["/opt/venv/bin/cleave", "serve"], done.stdout


def test_the_root_file_system_is_read_only(first: Container) -> None:
    done = first.exec("touch", "/opt/cleave/written")
    assert done.returncode != 0 and "Read-only file system" in done.stderr, done
    store = first.image.env()["CLEAVE_STORE"]
    done = first.exec("sh", "-c", f"touch {store}/.probe && rm {store}/.probe && touch /tmp/x")
    assert done.returncode == 0, done.stderr


def test_the_healthcheck_passes(image: Image, first: Container) -> None:
    kind, *argv = image.healthcheck
    assert kind == "CMD" and argv, image.healthcheck
    done = first.exec(*argv)
    assert done.returncode == 0, done.stderr
    status, body, _ = get(first.base + "/readyz")
    assert status == 200 and json.loads(body)["status"] == "ready"
    assert "seeded from the image's baked built-ins" in first.log()


@pytest.fixture(scope="module")
def fractured(first: Container, tmp_path_factory: pytest.TempPathFactory) -> tuple[str, bytes]:
    """The README's curl against the first container: its result ID and the GLB."""
    cwd = tmp_path_factory.mktemp("curl")
    argv = [*readme_curl(first.port), "-sS", "--fail", "-D", "headers.txt"]
    done = subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr + first.log()[-3000:]
    headers = (cwd / "headers.txt").read_text().lower()
    assert "content-type: model/gltf-binary" in headers
    found = re.search(r"^cleave-result: (res_\w+)", headers, re.M)
    assert found, headers
    return found.group(1), (cwd / "fragments.glb").read_bytes()


def test_the_readme_curl_fractures_the_sample(first: Container, fractured: Any) -> None:
    result_id, glb = fractured
    assert glb_nodes(glb) > 1
    status, stored, _ = get(f"{first.base}/v1/results/{result_id}/glb")
    assert status == 200 and stored == glb


def test_the_image_serves_the_viewer(image: Image, first: Container) -> None:
    # The viewer's static files ship as package data: the image's COPY of service/ and the
    # non-editable install must carry every one the work tree has, and the service serve
    # them. (Compared with the image's installed copy, not the work tree's, which another
    # engineer may rebuild while this runs.)
    static = REPO / "service" / "cleave" / "api" / "static" / "viewer"
    names = sorted(p.name for p in static.iterdir() if p.is_file())
    assert "index.html" in names, "no viewer in the work tree"
    (installed,) = image.rootfs.glob("opt/venv/lib/python3.*/site-packages/cleave/api/static")
    assert sorted(p.name for p in (installed / "viewer").iterdir()) == names
    for name in names:
        url = f"{first.base}/viewer" + ("" if name == "index.html" else f"/{name}")
        status, body, _ = get(url)
        assert status == 200 and body == (installed / "viewer" / name).read_bytes(), url


def test_a_restart_on_the_same_volumes_serves_the_stored_result(  # last: stops `first`
    image: Image,
    volumes: dict[str, Path],
    first: Container,
    fractured: tuple[str, bytes],
    tmp_path_factory: pytest.TempPathFactory,
) -> None:
    result_id, glb = fractured
    _, meta, _ = get(f"{first.base}/v1/results/{result_id}")
    # docker stop: the service is PID 1 (no --init); it shuts down gracefully, and the
    # signal uvicorn re-raises afterwards is ignored by PID 1 (no handler): exit 0.
    status = first.stop()
    log = first.log()
    assert "Application shutdown complete" in log, log[-3000:]
    assert status == 0, f"exit status {status} on SIGTERM:\n{log[-3000:]}"
    first.remove()

    again = Container(
        image, f"cleave-again-{os.getpid()}", tmp_path_factory.mktemp("again"), volumes
    )
    try:
        seconds = again.start()
        print(f"\nrestart on the same volumes to /healthz: {seconds:.1f} s")
        assert "seeded from" not in again.log() and "filled from" not in again.log()
        status, stored, headers = get(f"{again.base}/v1/results/{result_id}/glb")
        assert status == 200 and stored == glb, "the stored result changed across a restart"
        assert headers.get("content-type") == "model/gltf-binary"
        status, meta_again, _ = get(f"{again.base}/v1/results/{result_id}")
        assert status == 200 and meta_again == meta
        assert again.stop() == 0
    finally:
        again.remove()
