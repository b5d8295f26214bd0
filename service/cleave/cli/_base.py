"""Shared CLI plumbing: one-line errors, JSON output and options with a shown default."""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import click

from cleave_geometry.errors import CleaveError

F = TypeVar("F", bound=Callable[..., Any])


class CleaveGroup(click.Group):
    """A click group whose every failure is one line on stderr and a non-zero exit.

    Exit codes: 1 for a refused input (a :class:`CleaveError`), 2 for a usage error.
    """

    def main(  # type: ignore[override]
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        **extra: Any,
    ) -> Any:
        try:
            return super().main(args=args, prog_name=prog_name, standalone_mode=False, **extra)
        except click.exceptions.Exit as exc:
            sys.exit(exc.exit_code)
        except click.Abort:
            _fail("aborted", 130)
        except click.UsageError as exc:
            ctx = exc.ctx
            where = f"{ctx.command_path}: " if ctx is not None else ""
            _fail(f"{where}{exc.format_message()}".replace("\n", " "), 2)
        except click.ClickException as exc:
            _fail(exc.format_message().replace("\n", " "), exc.exit_code or 1)
        except CleaveError as exc:
            _fail(str(exc).replace("\n", " "), 1)
        except (OSError, MemoryError) as exc:
            _fail(_describe_os_error(exc), 1)
        except KeyboardInterrupt:
            _fail("interrupted", 130)


def _describe_os_error(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc) or type(exc).__name__


def _fail(message: str, code: int) -> None:
    click.echo(f"cleave: error: {message}", err=True)
    sys.exit(code)


def emit_json(data: Any) -> None:
    """Print ``data`` as indented JSON on stdout."""
    click.echo(json.dumps(data, indent=2, sort_keys=True, allow_nan=False))


def option_with_default(
    flag: str, kind: click.ParamType[Any, Any], default: Any, text: str
) -> Callable[[F], F]:
    """The option ``flag`` of type ``kind``, help ``text``, whose default ``--help`` shows."""
    return click.option(flag, type=kind, default=default, show_default=True, help=text)


def parse_vec3(value: str | None, name: str) -> tuple[float, float, float] | None:
    """An ``x,y,z`` option value as three floats (``None`` stays ``None``)."""
    if value is None:
        return None
    try:
        parts = [float(x) for x in value.split(",")]
    except ValueError:
        raise click.BadParameter(
            f"expected x,y,z numbers, got {value!r}", param_hint=name
        ) from None
    if len(parts) != 3:
        raise click.BadParameter(f"expected three numbers x,y,z, got {value!r}", param_hint=name)
    return (parts[0], parts[1], parts[2])
