"""Shared helpers of the deployment tests: the repository's docker/ files, the tools the
checks need (missing ones fail the test with the fix), and a reader of the Dockerfile."""

from __future__ import annotations

import json
import re
import shlex
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOCKER = REPO / "docker"
DOCKERFILE = DOCKER / "Dockerfile"
CHART = DOCKER / "helm" / "cleave"
BIN = REPO / ".venv" / "bin"
HELM = REPO / ".tools" / "bin" / "helm"
#: The Kubernetes version the manifests are validated against (schemas shipped by the
#: pinned kubernetes-validate; nothing is fetched).
K8S_VERSION = "1.33.0"


def tool(path: Path) -> Path:
    """``path`` when the tool is there; otherwise the test fails (it does not skip)."""
    if not path.is_file():
        pytest.fail(
            f"{path.relative_to(REPO)} is missing: run `make test-setup` (it builds/installs it)"
        )
    return path


@dataclass
class Instruction:
    keyword: str
    args: str
    line: int


@dataclass
class Stage:
    base: str
    name: str | None
    instructions: list[Instruction] = field(default_factory=list)

    def all(self, keyword: str) -> list[Instruction]:
        return [i for i in self.instructions if i.keyword == keyword]

    def env(self) -> dict[str, str]:
        """The stage's ENV values (``KEY=value`` forms; ``$PATH``-style left as written)."""
        out: dict[str, str] = {}
        for ins in self.all("ENV"):
            for token in shlex.split(ins.args):
                key, _, value = token.partition("=")
                out[key] = value
        return out

    def exec_form(self, keyword: str) -> list[str]:
        """The JSON (exec) form of the last ``keyword`` instruction."""
        found = self.all(keyword)
        assert found, f"the runtime stage has no {keyword}"
        args = found[-1].args
        if keyword == "HEALTHCHECK":
            args = args.split("CMD", 1)[1]
        value = json.loads(args)
        assert isinstance(value, list), f"{keyword} is not in exec (JSON) form"
        return [str(v) for v in value]

    def copies(self) -> dict[str, Path]:
        """Image path -> repository file, for the stage's ``COPY`` from the context."""
        out: dict[str, Path] = {}
        for ins in self.all("COPY"):
            parts = [p for p in shlex.split(ins.args) if not p.startswith("--")]
            if any(p.startswith("--from") for p in shlex.split(ins.args)):
                continue
            *sources, dest = parts
            for src in sources:
                target = dest + Path(src).name if dest.endswith("/") else dest
                out[target] = REPO / src
        return out


def parse_dockerfile(path: Path = DOCKERFILE) -> list[Stage]:
    """The Dockerfile's stages with their instructions (continuations joined); a base
    given by an ``ARG`` before the first ``FROM`` reads as that argument's default."""
    stages: list[Stage] = []
    text = path.read_text(encoding="utf-8")
    logical: list[tuple[int, str]] = []
    buf, start = "", 0
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not buf and (not line or line.startswith("#")):
            continue
        if buf and line.startswith("#"):
            continue
        if not buf:
            start = n
        if line.endswith("\\"):
            buf += line[:-1] + " "
            continue
        logical.append((start, buf + line))
        buf = ""
    global_args: dict[str, str] = {}
    for n, line in logical:
        keyword, _, args = line.partition(" ")
        keyword = keyword.upper()
        if keyword == "ARG" and not stages:
            name, _, default = args.strip().partition("=")
            global_args[name] = default
        elif keyword == "FROM":
            m = re.fullmatch(r"(\S+)(?:\s+AS\s+(\S+))?", args.strip(), re.IGNORECASE)
            assert m, f"Dockerfile:{n}: unreadable FROM"
            base = re.sub(r"\$\{?(\w+)\}?", lambda v: global_args[v.group(1)], m.group(1))
            stages.append(Stage(base, m.group(2)))
        elif stages:
            stages[-1].instructions.append(Instruction(keyword, args.strip(), n))
    return stages


@pytest.fixture(scope="session")
def runtime_stage() -> Stage:
    """The image's last stage (what runs)."""
    return parse_dockerfile()[-1]
