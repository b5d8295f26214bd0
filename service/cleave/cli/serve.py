"""``cleave serve``: the HTTP service (uvicorn)."""

from __future__ import annotations

import logging

import click


@click.command("serve")
@click.option("--host", default=None, help="interface to bind  [env CLEAVE_HOST; 127.0.0.1]")
@click.option("--port", default=None, type=click.IntRange(0, 65535), help="[env CLEAVE_PORT; 8000]")
@click.option(
    "--store",
    default=None,
    help="store directory, or s3://bucket/prefix (endpoint: env CLEAVE_S3_ENDPOINT; "
    "credentials: AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY)  [env CLEAVE_STORE; var/store]",
)
@click.option("--api-key", default=None, help="require this key for writes  [env CLEAVE_API_KEY]")
@click.option(
    "--max-body-bytes", default=None, type=click.IntRange(1), help="[env CLEAVE_MAX_BODY_BYTES]"
)
@click.option(
    "--max-triangles", default=None, type=click.IntRange(1), help="[env CLEAVE_MAX_TRIANGLES]"
)
@click.option(
    "--max-pattern-cells",
    default=None,
    type=click.IntRange(1),
    help="[env CLEAVE_MAX_PATTERN_CELLS]",
)
@click.option(
    "--workers", default=None, type=click.IntRange(0), help="worker threads (0: one per core)"
)
@click.option(
    "--engine-threads",
    default=None,
    type=click.IntRange(0, 8),
    help="threads one fracture uses (0: one per core)",
)
@click.option(
    "--queue-size", default=None, type=click.IntRange(0), help="waiting requests before 503"
)
@click.option("--no-seed", is_flag=True, help="do not seed the built-in patterns and sample mesh")
@click.option("--no-warm", is_flag=True, help="do not warm the engine before serving")
@click.option(
    "--log-level",
    default="info",
    show_default=True,
    type=click.Choice(["critical", "error", "warning", "info", "debug"]),
)
def serve(
    host: str | None,
    port: int | None,
    store: str | None,
    api_key: str | None,
    max_body_bytes: int | None,
    max_triangles: int | None,
    max_pattern_cells: int | None,
    workers: int | None,
    engine_threads: int | None,
    queue_size: int | None,
    no_seed: bool,
    no_warm: bool,
    log_level: str,
) -> None:
    """Serve the HTTP API. Flags override CLEAVE_* environment variables.

    On start the store is seeded with the built-in patterns and the sample mesh (alias
    `sample`), and the engine is warmed, before the first request is accepted.
    """
    import uvicorn

    from cleave.api.app import create_app
    from cleave.api.config import Settings
    from cleave.api.protocol import ProblemH11Protocol

    try:
        settings = Settings.from_env(
            host=host,
            port=port,
            store=store,
            api_key=api_key,
            max_body_bytes=max_body_bytes,
            max_triangles=max_triangles,
            max_pattern_cells=max_pattern_cells,
            workers=workers,
            engine_threads=engine_threads,
            queue_size=queue_size,
            seed=False if no_seed else None,
            warm=False if no_warm else None,
        )
    except ValueError as exc:
        raise click.UsageError(str(exc)) from None
    click.echo(
        f"cleave: serving on http://{settings.host}:{settings.port} "
        f"(store {settings.store}, writes {'need the API key' if settings.api_key else 'open'})",
        err=True,
    )
    handler = logging.StreamHandler()
    handler.setFormatter(logging.Formatter("%(levelname)s:     %(message)s"))
    cleave_log = logging.getLogger("cleave")
    cleave_log.addHandler(handler)
    cleave_log.setLevel(log_level.upper())
    uvicorn.run(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level=log_level,
        access_log=False,
        timeout_graceful_shutdown=5,
        http=ProblemH11Protocol,  # problem+json even for requests that are not valid HTTP
    )
