"""A real MinIO server on 127.0.0.1 for the S3 store tests, one per test process.

The binary is built by ``make test-setup`` (``scripts/install-minio.sh``) into ``.tools/bin``;
``CLEAVE_MINIO`` names another one. When it is missing the S3 tests fail (they are never
run only against a mock) unless ``CLEAVE_SKIP_S3=1`` asks to skip them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
import urllib.error
import urllib.request
import uuid
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest

from cleave.store import LocalStore, Store
from cleave.store.s3 import S3Options, S3Store
from tests.live_server import free_port

REPO = Path(__file__).resolve().parents[2]
MINIO = Path(os.environ.get("CLEAVE_MINIO") or REPO / ".tools" / "bin" / "minio")
ACCESS_KEY = "cleave-test"
SECRET_KEY = "cleave-test-secret"
START_TIMEOUT = 60.0


@dataclass(frozen=True)
class Minio:
    """A running MinIO: its endpoint, a bucket made for the session and the credentials."""

    endpoint: str
    bucket: str
    access_key: str = ACCESS_KEY
    secret_key: str = SECRET_KEY

    def store(
        self,
        prefix: str = "",
        *,
        record_ttl: float = 10.0,
        page_size: int = 1000,
        **options: bool,
    ) -> S3Store:
        """An S3Store on the session bucket under ``prefix`` (``record_ttl``,
        ``page_size``: as :class:`S3Store`'s; ``options``: :class:`S3Options` fields)."""
        return S3Store(
            self.bucket,
            prefix,
            S3Options(endpoint=self.endpoint, **options),
            access_key=self.access_key,
            secret_key=self.secret_key,
            record_ttl=record_ttl,
            page_size=page_size,
        )


def minio_binary() -> Path:
    """The MinIO binary; fails (or skips, with ``CLEAVE_SKIP_S3=1``) when it is absent."""
    if os.environ.get("CLEAVE_SKIP_S3") == "1":
        pytest.skip("CLEAVE_SKIP_S3=1: the S3 store tests are skipped")
    if not (MINIO.is_file() and os.access(MINIO, os.X_OK)):
        pytest.fail(
            f"the MinIO server for the S3 store tests is missing ({MINIO}): run `make test-setup` "
            "(it builds MinIO into .tools/bin), or set CLEAVE_SKIP_S3=1 to skip these tests",
            pytrace=False,
        )
    return MINIO


def _live(endpoint: str) -> bool:
    try:
        with urllib.request.urlopen(f"{endpoint}/minio/health/live", timeout=2) as r:
            return bool(r.status == 200)
    except (urllib.error.URLError, OSError):
        return False


def _start(binary: Path, data: Path, log: Path) -> tuple[subprocess.Popen[bytes], str]:
    """Start MinIO on a free port; retried on a new port if another process took it."""
    env = {
        **os.environ,
        "MINIO_ROOT_USER": ACCESS_KEY,
        "MINIO_ROOT_PASSWORD": SECRET_KEY,
        "MINIO_BROWSER": "off",
        "MINIO_UPDATE": "off",
        "MINIO_CI_CD": "1",
    }
    for _attempt in range(3):
        port, console = free_port(), free_port()
        endpoint = f"http://127.0.0.1:{port}"
        with open(log, "ab") as out:
            proc = subprocess.Popen(
                [
                    str(binary),
                    "server",
                    str(data),
                    "--address",
                    f"127.0.0.1:{port}",
                    "--console-address",
                    f"127.0.0.1:{console}",
                    "--quiet",
                ],
                env=env,
                stdout=out,
                stderr=subprocess.STDOUT,
            )
        deadline = time.monotonic() + START_TIMEOUT
        while proc.poll() is None and time.monotonic() < deadline:
            if _live(endpoint):
                return proc, endpoint
            time.sleep(0.1)
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
            break
    tail = log.read_text(errors="replace")[-2000:]
    raise RuntimeError(f"MinIO did not become live on 127.0.0.1:\n{tail}")


@pytest.fixture(scope="session")
def minio(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Minio]:
    """A MinIO server for this test process (each xdist worker has its own)."""
    binary = minio_binary()
    root = tmp_path_factory.mktemp("minio")
    proc, endpoint = _start(binary, root / "data", root / "minio.log")
    try:
        server = Minio(endpoint, f"cleave-{uuid.uuid4().hex[:12]}")
        server.store(create_bucket=True)  # creates the session bucket
        yield server
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=10)
        shutil.rmtree(root / "data", ignore_errors=True)


@pytest.fixture
def s3_prefix() -> str:
    """A fresh prefix in the session bucket: each test sees an empty store."""
    return f"t-{uuid.uuid4().hex[:12]}"


#: ``open()`` a store at the test's location; called again, a second replica of it.
Opener = Callable[[], Store]


@pytest.fixture(params=["local", "s3"])
def opener(request: pytest.FixtureRequest, tmp_path: Path) -> Opener:
    """Both backends: a local directory, and a prefix of the real MinIO."""
    if request.param == "local":
        return lambda: LocalStore(tmp_path / "store")
    minio: Minio = request.getfixturevalue("minio")
    prefix: str = request.getfixturevalue("s3_prefix")
    return lambda: minio.store(prefix)
