"""Settings from the environment and flags; ``cleave serve`` wiring (uvicorn patched)."""

from __future__ import annotations

from typing import Any

import pytest
from click.testing import CliRunner

from cleave.api.config import Settings
from cleave.cli import cli


def test_settings_from_env_and_overrides() -> None:
    env = {
        "CLEAVE_PORT": "9001",
        "CLEAVE_API_KEY": "k",
        "CLEAVE_WARM": "no",
        "CLEAVE_MAX_TRIANGLES": "5",
        "CLEAVE_STORE": "/tmp/x",
    }
    s = Settings.from_env(env, port=9002, host=None)
    assert s.port == 9002 and s.host == "127.0.0.1"  # flag wins; None is "not given"
    assert s.api_key == "k" and s.warm is False and s.max_triangles == 5
    assert str(s.store_path) == "/tmp/x"
    assert Settings.from_env({}).worker_count >= 1
    assert Settings.from_env({"CLEAVE_API_KEY": ""}).api_key is None
    with pytest.raises(ValueError, match="CLEAVE_PORT"):
        Settings.from_env({"CLEAVE_PORT": "eighty"})
    with pytest.raises(ValueError, match="CLEAVE_SEED"):
        Settings.from_env({"CLEAVE_SEED": "maybe"})


def test_serve_builds_the_app_from_flags(monkeypatch: pytest.MonkeyPatch) -> None:
    calls: list[dict[str, Any]] = []

    def fake_run(app: Any, **kwargs: Any) -> None:
        calls.append({"settings": app.state.settings, **kwargs})

    monkeypatch.setattr("uvicorn.run", fake_run)
    runner = CliRunner()
    result = runner.invoke(
        cli,
        ["serve", "--port", "8123", "--api-key", "s", "--max-body-bytes", "1000", "--no-warm"],
        env={"CLEAVE_HOST": "127.0.0.2", "CLEAVE_QUEUE_SIZE": "3"},
    )
    assert result.exit_code == 0, result.output
    (call,) = calls
    s = call["settings"]
    assert (call["host"], call["port"]) == ("127.0.0.2", 8123)
    assert s.api_key == "s" and s.max_body_bytes == 1000 and s.queue_size == 3
    assert s.warm is False and s.seed is True


def test_serve_refuses_a_bad_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("uvicorn.run", lambda *a, **k: None)
    result = CliRunner().invoke(cli, ["serve"], env={"CLEAVE_WORKERS": "many"})
    assert result.exit_code == 2  # a usage error (cleave.cli._base)
    assert "CLEAVE_WORKERS" in result.output


def test_engine_threads_from_flag_and_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    from cleave.api.app import create_app
    from cleave.engine import engine_threads, set_engine_threads

    calls: list[Settings] = []
    monkeypatch.setattr("uvicorn.run", lambda app, **kw: calls.append(app.state.settings))
    result = CliRunner().invoke(cli, ["serve", "--engine-threads", "1", "--no-warm"])
    assert result.exit_code == 0, result.output
    assert calls[-1].engine_threads == 1
    assert Settings.from_env({"CLEAVE_ENGINE_THREADS": "3"}).engine_threads == 3
    try:
        create_app(Settings(engine_threads=1))  # the app hands it to the engine
        assert engine_threads() == 1
    finally:
        set_engine_threads(None)


def test_serve_refuses_bad_engine_threads(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("uvicorn.run", lambda *a, **k: None)
    result = CliRunner().invoke(cli, ["serve", "--engine-threads", "9"])
    assert result.exit_code == 2
    assert "--engine-threads" in result.output and "0<=x<=8" in result.output
    result = CliRunner().invoke(cli, ["serve"], env={"CLEAVE_ENGINE_THREADS": "lots"})
    assert result.exit_code == 2
    assert "CLEAVE_ENGINE_THREADS" in result.output


def test_one_parser_for_every_cleave_variable() -> None:
    """Settings, the engine and the S3 store read their variables with ``cleave.env``: the
    same value means the same everywhere, and a bad one is refused with its name."""
    from cleave.env import env_setting, parse_setting
    from cleave.errors import SettingError
    from cleave.store.s3 import S3Options

    assert parse_setting("warm", "bool", " Yes ") is True
    assert parse_setting("s3_region", "str | None", "") is None
    assert env_setting("engine_threads", "int", {}) is None
    assert env_setting("engine_threads", "int", {"CLEAVE_ENGINE_THREADS": "3"}) == 3
    with pytest.raises(SettingError, match=r"CLEAVE_ENGINE_THREADS: must be at least 0, got -2"):
        Settings.from_env({"CLEAVE_ENGINE_THREADS": "-2"})
    with pytest.raises(SettingError, match=r"CLEAVE_WORKERS: not a valid int: 'many'"):
        Settings.from_env({"CLEAVE_WORKERS": "many"})
    env = {"CLEAVE_S3_CREATE_BUCKET": "maybe"}
    with pytest.raises(SettingError, match="CLEAVE_S3_CREATE_BUCKET: not a valid bool"):
        S3Options.from_env(env)
    with pytest.raises(SettingError, match="CLEAVE_S3_CREATE_BUCKET: not a valid bool"):
        Settings.from_env(env)
    assert S3Options.from_env({"CLEAVE_S3_REGION": "eu-west-1"}) == S3Options(None, "eu-west-1")
