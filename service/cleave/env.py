"""The one reader of ``CLEAVE_*`` variables: each value is parsed here, and a bad one is
refused with a :class:`~cleave.errors.SettingError` naming the variable.

:class:`cleave.api.config.Settings` reads every field through :func:`parse_setting`;
the engine (``CLEAVE_ENGINE_THREADS``) and the S3 store (``CLEAVE_S3_*``), which sit
below the API and are also used without it, read theirs through :func:`env_setting`, so
a value means the same, and is refused the same way, wherever it is read.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

from cleave.errors import SettingError

ENV_PREFIX = "CLEAVE_"

_TRUE = ("1", "true", "yes", "on")
_FALSE = ("0", "false", "no", "off")


def variable(name: str) -> str:
    """The variable of the setting ``name``: ``engine_threads`` → ``CLEAVE_ENGINE_THREADS``."""
    return ENV_PREFIX + name.upper()


def parse_setting(name: str, kind: str, raw: str, *, minimum: int | None = None) -> Any:
    """The value of setting ``name`` of type ``kind`` (``"bool"``, ``"int"``, ``"str"``,
    ``"str | None"``) written as ``raw``; ``minimum`` bounds an ``int``.

    Booleans are ``1/true/yes/on`` or ``0/false/no/off`` (any case); an empty
    ``str | None`` is ``None``. Raises :class:`SettingError` for anything else.
    """
    if kind == "bool":
        low = raw.strip().lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise SettingError(f"{variable(name)}: not a valid bool: {raw!r}")
    if kind == "int":
        try:
            value = int(raw)
        except ValueError:
            raise SettingError(f"{variable(name)}: not a valid int: {raw!r}") from None
        if minimum is not None and value < minimum:
            raise SettingError(f"{variable(name)}: must be at least {minimum}, got {value}")
        return value
    if kind == "str | None":
        return raw or None
    return raw


def env_setting(
    name: str,
    kind: str,
    environ: Mapping[str, str] | None = None,
    *,
    minimum: int | None = None,
) -> Any:
    """The parsed ``CLEAVE_<NAME>`` of ``environ`` (default: the process environment),
    or ``None`` when it is not set; see :func:`parse_setting`."""
    env = os.environ if environ is None else environ
    raw = env.get(variable(name))
    return None if raw is None else parse_setting(name, kind, raw, minimum=minimum)


__all__ = ["ENV_PREFIX", "env_setting", "parse_setting", "variable"]
