"""The Python client's generated files match their generators (as ``src/openapi.ts`` does
for the TypeScript client), and the generators do what they say."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPTS = ROOT / "clients/python/scripts"
PACKAGE = ROOT / "clients/python/cleave_client"


def _script(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"cleave_client_{name}", SCRIPTS / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


generate_models = _script("generate_models")
unasync = _script("unasync")


def test_openapi_models_match_the_description() -> None:
    spec = json.loads((ROOT / "openapi/openapi.json").read_text(encoding="utf-8"))
    fresh = generate_models.render(spec)
    assert (PACKAGE / "_openapi.py").read_text(encoding="utf-8") == fresh, (
        "cleave_client/_openapi.py is stale: run python clients/python/scripts/generate_models.py"
    )


def test_every_schema_is_a_model() -> None:
    from cleave_client import _openapi

    spec = json.loads((ROOT / "openapi/openapi.json").read_text(encoding="utf-8"))
    assert sorted(_openapi.__all__) == sorted(spec["components"]["schemas"])
    assert _openapi.MeshInfo.__required_keys__ == frozenset(
        spec["components"]["schemas"]["MeshInfo"]["required"]
    )


def test_sync_client_is_generated_from_the_async_one() -> None:
    fresh = unasync.unasync((PACKAGE / "_async.py").read_text(encoding="utf-8"))
    assert (PACKAGE / "_sync.py").read_text(encoding="utf-8") == fresh, (
        "cleave_client/_sync.py is stale: run python clients/python/scripts/unasync.py"
    )


def test_check_mode_reports_a_stale_module(tmp_path: Path) -> None:
    out = tmp_path / "_openapi.py"
    out.write_text("# stale\n", encoding="utf-8")
    assert generate_models.main(["--check", "--output", str(out)]) == 1
    assert generate_models.main(["--output", str(out)]) == 0
    assert generate_models.main(["--check", "--output", str(out)]) == 0


def test_unasync_rules() -> None:
    source = (
        "import asyncio\n"
        "from collections.abc import AsyncIterator\n"
        "class AsyncFractureStream:\n"
        "    async def __aenter__(self) -> AsyncFractureStream:\n"
        "        await asyncio.sleep(0.1)\n"
        "        async with self._http.stream() as r:\n"
        "            async for chunk in r.aiter_bytes():\n"
        "                await r.aread()\n"
        "        await self.aclose()\n"
        "        return await anext(self._it)  # StopAsyncIteration\n"
    )
    expected = (
        unasync.BANNER + "from collections.abc import Iterator\n"
        "class FractureStream:\n"
        "    def __enter__(self) -> FractureStream:\n"
        "        time.sleep(0.1)\n"
        "        with self._http.stream() as r:\n"
        "            for chunk in r.iter_bytes():\n"
        "                r.read()\n"
        "        self.close()\n"
        "        return next(self._it)  # StopIteration\n"
    )
    assert unasync.unasync(source) == expected


SYNTHETIC: dict[str, Any] = {
    "components": {
        "schemas": {
            "Box": {
                "description": "Refers to Inner, which must come first.",
                "properties": {
                    "inner": {"$ref": "#/components/schemas/Inner"},
                    "pick": {"oneOf": [{"$ref": "#/components/schemas/Inner"}, {"type": "string"}]},
                },
                "required": ["inner"],
                "type": "object",
            },
            "Choice": {
                "oneOf": [{"$ref": "#/components/schemas/Inner"}, {"type": "string"}],
            },
            "Inner": {
                "properties": {
                    "kind": {"enum": ["a", "b"], "type": "string"},
                    "const": {"const": "z", "type": "string"},
                    "count": {"anyOf": [{"type": "integer"}, {"type": "null"}]},
                    "xyz": {"prefixItems": [{"type": "number"}] * 3, "type": "array"},
                    "extra": {"additionalProperties": {"type": "integer"}, "type": "object"},
                    "anything": {"title": "Anything"},
                },
                "required": ["kind", "count"],
                "type": "object",
            },
            "Keywords": {
                "properties": {"from": {"type": "string"}, "ok": {"type": "boolean"}},
                "required": ["from"],
                "type": "object",
            },
        }
    }
}


def test_generator_on_a_synthetic_description() -> None:
    source = generate_models.render(SYNTHETIC)
    names: dict[str, Any] = {}
    exec(compile(source, "<generated>", "exec", dont_inherit=True), names)
    assert source.index("class Inner(") < source.index("class Box(")
    assert names["Inner"].__required_keys__ == {"kind", "count"}
    assert names["Inner"].__optional_keys__ == {"const", "xyz", "extra", "anything"}
    assert names["Keywords"].__required_keys__ == {"from"}  # functional form for a keyword
    for line in (
        '    kind: Literal["a", "b"]',
        '    const: NotRequired[Literal["z"]]',
        "    count: int | None",
        "    xyz: NotRequired[list[float]]",
        "    extra: NotRequired[dict[str, int]]",
        "    anything: NotRequired[Any]",
        "    pick: NotRequired[Choice]",  # an inline schema equal to a named one
        "Choice: TypeAlias = Inner | str",
    ):
        assert line in source.splitlines(), line
    assert names["__all__"] == ["Box", "Choice", "Inner", "Keywords"]


def test_generator_quotes_a_self_reference_and_refuses_a_cycle() -> None:
    spec = {
        "components": {
            "schemas": {
                "Node": {
                    "properties": {"next": {"$ref": "#/components/schemas/Node"}},
                    "type": "object",
                }
            }
        }
    }
    # A schema may name itself (quoted: the class does not exist while its body runs).
    source = generate_models.render(spec)
    assert '    next: NotRequired["Node"]' in source.splitlines()
    exec(compile(source, "<generated>", "exec", dont_inherit=True), {})
    spec["components"]["schemas"]["Other"] = {
        "properties": {"node": {"$ref": "#/components/schemas/Node"}},
        "type": "object",
    }
    spec["components"]["schemas"]["Node"]["properties"]["other"] = {
        "$ref": "#/components/schemas/Other"
    }
    with pytest.raises(SystemExit, match="refers to itself"):
        generate_models.render(spec)
