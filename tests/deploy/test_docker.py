"""docker/: the Dockerfile (hadolint, and what the image must be), the compose file and
the build context (.dockerignore). No Docker engine is used."""

from __future__ import annotations

import re
import subprocess
import tomllib
from pathlib import Path
from typing import Any

import yaml

from .conftest import BIN, DOCKER, DOCKERFILE, REPO, Stage, parse_dockerfile, tool


def test_hadolint_passes() -> None:
    hadolint = tool(BIN / "hadolint")
    done = subprocess.run(
        [str(hadolint), str(DOCKERFILE)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stdout + done.stderr


def test_stages_are_pinned_and_slim() -> None:
    stages = parse_dockerfile()
    assert [s.name for s in stages] == ["builder", "runtime"]
    for stage in stages:
        assert re.fullmatch(r"python:3\.11\.\d+-slim-[a-z]+", stage.base), stage.base
    assert stages[0].base == stages[1].base, "builder and runtime should share the base"


def test_the_base_is_an_argument_defaulting_to_the_official_image() -> None:
    # `make image-build` passes a base made from Debian packages; `docker build` without
    # --build-arg BASE gets the official image, pinned by tag.
    text = DOCKERFILE.read_text(encoding="utf-8")
    assert re.findall(r"^FROM (\S+)", text, re.M) == ["${BASE}", "${BASE}"]
    (default,) = re.findall(r"^ARG BASE=(\S+)$", text, re.M)
    assert re.fullmatch(r"python:3\.11\.\d+-slim-bookworm", default), default
    assert text.index("ARG BASE=") < text.index("FROM ")


def test_no_parser_directive_pulls_a_frontend() -> None:
    # `# syntax=...` makes `docker build` pull that frontend image first, which fails
    # offline; without it the builder's own frontend reads the file.
    text = DOCKERFILE.read_text(encoding="utf-8")
    assert not re.search(r"^#\s*syntax\s*=", text, re.M | re.I)


def _copied_names(instructions: list[Any]) -> set[str]:
    """The file names the ``COPY`` instructions among ``instructions`` copy."""
    names = set()
    for i in instructions:
        if i.keyword == "COPY":
            names |= {Path(src).name for src in i.args.split()[:-1] if not src.startswith("--")}
    return names


def test_dependencies_are_installed_before_the_sources_are_copied() -> None:
    ins = parse_dockerfile()[0].instructions
    deps = [n for n, i in enumerate(ins) if i.keyword == "RUN" and "-r requirements.txt" in i.args]
    assert len(deps) == 1, "one RUN installs the dependencies"
    # the metadata and pins only: a source change leaves the dependency layer cached
    assert _copied_names(ins[: deps[0]]) == {"constraints.txt", "pyproject.toml", "requirements.py"}
    sources = [n for n, i in enumerate(ins) if i.keyword == "COPY" and "service/" in i.args]
    assert sources and sources[0] > deps[0]
    (project,) = [i.args for i in ins if i.keyword == "RUN" and "'.[service]'" in i.args]
    assert "--no-deps" in project and "pip check" in project


def test_requirements_script_lists_the_project_and_service_dependencies() -> None:
    script = [str(BIN / "python"), str(DOCKER / "requirements.py"), str(REPO / "pyproject.toml")]
    done = subprocess.run([*script, "service"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    expected = project["dependencies"] + project["optional-dependencies"]["service"]
    assert done.stdout.split() == list(dict.fromkeys(expected))
    done = subprocess.run([*script, "no-such-extra"], capture_output=True, text=True, timeout=60)
    assert done.returncode != 0 and "no extra no-such-extra" in done.stderr


def test_install_uses_the_pins_and_is_not_editable() -> None:
    builder = parse_dockerfile()[0]
    installs = [i.args for i in builder.all("RUN") if "pip install" in i.args]
    project = [a for a in installs if "'.[service]'" in a]
    assert project, installs
    for args in installs:
        assert "-c constraints.txt" in args, args
        assert " -e " not in args and "--editable" not in args, args


def test_runtime_is_non_root_and_configured_by_environment(runtime_stage: Stage) -> None:
    users = runtime_stage.all("USER")
    assert users, "the runtime stage runs as root"
    uid = users[-1].args.split(":")[0]
    args = {a.args.split("=")[0]: a.args.split("=", 1)[1] for a in runtime_stage.all("ARG")}
    uid = args.get(uid.strip("${}"), uid)
    assert uid.isdigit() and int(uid) != 0
    env = runtime_stage.env()
    assert env["CLEAVE_HOST"] == "0.0.0.0"
    assert env["CLEAVE_PORT"] == "8000"
    assert env["CLEAVE_STORE"].startswith("/")
    assert env["NUMBA_CACHE_DIR"].startswith("/")
    assert env["PATH"].startswith("/opt/venv/bin:")
    exposed = [i.args for i in runtime_stage.all("EXPOSE")]
    assert exposed == [env["CLEAVE_PORT"]]
    # no Debian packages in the runtime image
    assert not [i for i in runtime_stage.all("RUN") if "apt-get" in i.args]


def test_image_scripts_are_copied_from_docker(runtime_stage: Stage) -> None:
    copies = runtime_stage.copies()
    entry = runtime_stage.exec_form("ENTRYPOINT")
    health = runtime_stage.exec_form("HEALTHCHECK")
    assert entry[0] in copies and copies[entry[0]] == DOCKER / "entrypoint.sh"
    assert health[-1] in copies and copies[health[-1]] == DOCKER / "healthcheck.py"
    for src in copies.values():
        assert src.is_file(), src
    assert (DOCKER / "entrypoint.sh").stat().st_mode & 0o111, "entrypoint.sh not executable"


def test_compose_builds_this_image_with_its_paths(runtime_stage: Stage) -> None:
    spec = yaml.safe_load((DOCKER / "compose.yaml").read_text(encoding="utf-8"))
    service = spec["services"]["cleave"]
    build = service["build"]
    assert (DOCKER / build["context"]).resolve() == REPO
    assert (REPO / build["dockerfile"]).resolve() == DOCKERFILE
    env = runtime_stage.env()
    mounts = {v.split(":")[1] for v in service["volumes"]}
    assert mounts == {env["CLEAVE_STORE"], env["NUMBA_CACHE_DIR"]}
    assert service["environment"]["CLEAVE_HOST"] == "0.0.0.0"
    assert service["environment"]["CLEAVE_PORT"] == env["CLEAVE_PORT"]
    assert service["ports"][0].endswith(":" + env["CLEAVE_PORT"])
    assert service["ports"][0].startswith("127.0.0.1:"), "publish on the loopback by default"
    # The S3 store settings are passed through from the shell.
    for key in ("CLEAVE_S3_ENDPOINT", "AWS_ACCESS_KEY_ID", "AWS_SECRET_ACCESS_KEY"):
        assert key in service["environment"] and service["environment"][key] is None


# -- the build context --------------------------------------------------------------------


def _pattern_regex(pattern: str) -> re.Pattern[str]:
    """A .dockerignore pattern (Go filepath.Match plus ``**``) as a regex on a path."""
    out, i = "", 0
    while i < len(pattern):
        if pattern.startswith("**", i):
            out += ".*"
            i += 2
            if pattern.startswith("/", i):
                out = out[:-2] + "(?:.*/)?"
                i += 1
            continue
        c = pattern[i]
        out += "[^/]*" if c == "*" else "[^/]" if c == "?" else re.escape(c)
        i += 1
    return re.compile(out)


def ignored(path: str, patterns: list[str]) -> bool:
    """Whether Docker leaves ``path`` out of the context (last matching pattern wins; a
    pattern matching a parent directory matches everything under it)."""
    parts = path.split("/")
    prefixes = ["/".join(parts[: n + 1]) for n in range(len(parts))]
    result = False
    for raw in patterns:
        negate = raw.startswith("!")
        rx = _pattern_regex(raw.lstrip("!").strip("/"))
        if any(rx.fullmatch(p) for p in prefixes):
            result = not negate
    return result


def dockerignore() -> list[str]:
    lines = (REPO / ".dockerignore").read_text(encoding="utf-8").splitlines()
    return [ln.strip() for ln in lines if ln.strip() and not ln.lstrip().startswith("#")]


def test_build_context_has_what_the_image_copies(runtime_stage: Stage) -> None:
    patterns = dockerignore()
    builder = parse_dockerfile()[0]
    sources = [p.relative_to(REPO) for p in runtime_stage.copies().values()]
    for ins in builder.all("COPY"):
        *srcs, _ = (a for a in ins.args.split() if not a.startswith("--"))
        sources += [Path(s) for s in srcs]
    for src in sources:
        local = REPO / src
        files = [local] if local.is_file() else list(local.rglob("*.py"))
        assert files, src
        for f in files[:50]:
            rel = str(f.relative_to(REPO))
            if "__pycache__" in rel:
                continue
            assert not ignored(rel, patterns), f"{rel} is left out of the build context"


def test_build_context_leaves_out_local_state() -> None:
    patterns = dockerignore()
    for path in [
        ".venv/bin/python",
        ".tools/bin/helm",
        ".git/HEAD",
        "var/store/index.jsonl",
        "tests/conftest.py",
        ".pytest_cache/v/cache/nodeids",
        "tools/gltf-validator/node_modules/x/index.js",
        "geometry/cleave_geometry/__pycache__/_voronoi_kernel._clip-30.py311.nbi",
        "service/cleave/api/__pycache__/app.cpython-311.pyc",
        "patterns/cleave_patterns/x.nbc",
        "cleave.egg-info/PKG-INFO",
        "build/lib/cleave/__init__.py",
        "docker/helm/cleave/values.yaml",
    ]:
        assert ignored(path, patterns), f"{path} would be sent to the Docker daemon"


def test_the_image_checks_run_in_make_test() -> None:
    # tests/deploy/image_checks.py has no test_ prefix (the default pytest run leaves the
    # built image alone); `make image-test`, one of the CHECKS of `make test`, runs it.
    mk = (REPO / "mk" / "deploy.mk").read_text(encoding="utf-8")
    assert "CHECKS += image-test" in mk
    recipe = mk.split("\nimage-test:", 1)[1].split("\n\n", 1)[0]
    assert "pytest tests/deploy/image_checks.py" in recipe
    assert (REPO / "tests" / "deploy" / "image_checks.py").is_file()
