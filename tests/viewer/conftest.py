"""The viewer's browser tests: a real ``cleave serve`` on 127.0.0.1 (with an API key) and
Debian's Chromium (``/usr/bin/chromium``, installed by ``make test-setup``) driven by
Playwright, which never downloads a browser of its own. Screenshots go to
``out/viewer/`` (gitignored)."""

from __future__ import annotations

import os
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.live_server import free_port

REPO = Path(__file__).resolve().parents[2]
CLEAVE = REPO / ".venv" / "bin" / "cleave"
CHROMIUM = Path(os.environ.get("CLEAVE_CHROMIUM", "/usr/bin/chromium"))
ARTIFACTS = REPO / "out" / "viewer"
API_KEY = "viewer-test-key"
#: Chromium as root on a machine whose only network is the package registries.
CHROMIUM_FLAGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
READY_SECONDS = 180


@dataclass
class Server:
    url: str
    api_key: str


@pytest.fixture(scope="session")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    """``cleave serve`` in its own process on a free port, seeded and warm."""
    if not CLEAVE.exists():
        pytest.fail(f"{CLEAVE} is missing: run `make setup`")
    root = tmp_path_factory.mktemp("viewer-server")
    port = free_port()
    args = ["serve", "--host", "127.0.0.1", "--port", str(port), "--store", str(root / "store")]
    log_path = root / "serve.log"
    url = f"http://127.0.0.1:{port}"
    with log_path.open("wb") as log:
        proc = subprocess.Popen(
            [str(CLEAVE), *args, "--api-key", API_KEY], stdout=log, stderr=subprocess.STDOUT
        )
        try:
            _wait_ready(proc, url, log_path)
            yield Server(url, API_KEY)
        finally:
            proc.terminate()
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def _wait_ready(proc: subprocess.Popen[bytes], url: str, log_path: Path) -> None:
    deadline = time.monotonic() + READY_SECONDS
    while True:
        if proc.poll() is not None:
            tail = log_path.read_bytes()[-4000:].decode(errors="replace")
            pytest.fail(f"cleave serve exited ({proc.returncode}):\n{tail}")
        try:
            if httpx.get(f"{url}/readyz", timeout=5).status_code == 200:
                return
        except httpx.TransportError:
            pass
        if time.monotonic() > deadline:
            pytest.fail(f"cleave serve was not ready within {READY_SECONDS} s")
        time.sleep(0.25)


@pytest.fixture(scope="session")
def pw() -> Iterator[Any]:
    """Playwright (its driver only: the browser is Debian's)."""
    if not CHROMIUM.exists():
        pytest.fail(f"{CHROMIUM} is missing: run `make test-setup` (installs Debian's chromium)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        yield playwright


def launch(pw: Any, profile: Path, *extra_flags: str) -> Any:
    """Debian's Chromium, headless, with the fresh profile ``profile``."""
    return pw.chromium.launch_persistent_context(
        str(profile),
        executable_path=str(CHROMIUM),
        args=[*CHROMIUM_FLAGS, *extra_flags],
        headless=True,
        viewport={"width": 1280, "height": 800},
    )


@pytest.fixture(scope="session")
def browser_context(pw: Any, tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """The session's browser."""
    context = launch(pw, tmp_path_factory.mktemp("chromium-profile"))
    try:
        yield context
    finally:
        context.close()


@dataclass
class Console:
    """What the page wrote to its console: errors, and uncaught exceptions."""

    errors: list[str] = field(default_factory=list)

    def unexpected(self, allowed: tuple[str, ...] = ()) -> list[str]:
        return [e for e in self.errors if not any(a in e for a in allowed)]


@dataclass
class Viewer:
    """An open viewer page, the server behind it and the page's console."""

    page: Any
    server: Server
    console: Console

    def hook(self, expression: str, arg: Any = None) -> Any:
        """Evaluate ``expression`` with ``v`` bound to the page's ``window.cleaveViewer``."""
        return self.page.evaluate(
            f"(arg) => {{ const v = window.cleaveViewer; return {expression}; }}", arg
        )

    def state(self) -> dict[str, Any]:
        result: dict[str, Any] = self.hook("v.state()")
        return result

    def wait(self, condition: str, timeout_ms: int = 120_000) -> None:
        """Wait until ``condition`` (JS, ``v`` and ``s = v.state()`` bound) holds."""
        self.page.wait_for_function(
            f"() => {{ const v = window.cleaveViewer; if (!v) return false; const s = v.state(); "
            f"return v.ready && ({condition}); }}",
            timeout=timeout_ms,
        )

    def click_at(self, point: dict[str, float]) -> None:
        self.page.mouse.click(point["x"], point["y"])

    def screenshot(self, name: str, whole_page: bool = False) -> Path:
        """The 3D view (or the whole page) as ``out/viewer/<name>``."""
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        path = ARTIFACTS / name
        self.hook("v.render()")
        if whole_page:
            self.page.screenshot(path=str(path))
        else:
            self.page.locator("#view").screenshot(path=str(path))
        return path

    def pictures(self, name: str) -> tuple[Path, Path]:
        """The 3D view as ``out/viewer/<name>.png``, and the same view without the mesh,
        the fragments and their helpers as ``<name>-empty.png``."""
        shot = self.screenshot(f"{name}.png")
        self.hook("v.showObjects(false)")
        try:
            empty = self.screenshot(f"{name}-empty.png")
        finally:
            self.hook("v.showObjects(true)")
        return shot, empty


@pytest.fixture
def viewer(server: Server, browser_context: Any) -> Iterator[Viewer]:
    """The viewer, loaded, ready and paused, with the API key entered once."""
    page = browser_context.new_page()
    console = Console()
    page.on(
        "console",
        lambda m: (
            console.errors.append(f"{m.text} @ {m.location.get('url', '')}")
            if m.type == "error"
            else None
        ),
    )
    page.on("pageerror", lambda e: console.errors.append(f"uncaught: {e}"))
    page.goto(f"{server.url}/viewer")
    view = Viewer(page, server, console)
    view.wait("s.mesh !== null")
    page.fill("#api-key", server.api_key)
    page.dispatch_event("#api-key", "change")
    view.hook("v.pause()")
    try:
        yield view
    finally:
        page.close()
