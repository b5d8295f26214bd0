"""Cleave's HTTP service (FastAPI): ``cleave.api.app.create_app(settings)`` builds the
ASGI app; ``cleave.api.config.Settings`` configures it."""
