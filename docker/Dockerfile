# Cleave: the fracture-pattern HTTP service. Build from the repository root:
#
#   docker build -f docker/Dockerfile -t cleave:0.1.0 .
#
# Two stages: the builder installs the project with its pins (constraints.txt) into a
# virtualenv; the runtime is python:3.11-slim with that virtualenv, no compilers, no extra
# Debian packages, and a non-root user. Configuration is by CLEAVE_* environment variables
# (see service/cleave/api/config.py and docs/deploy.md). Where no registry for base images
# is reachable, `make image-build` builds it with buildah on a base made from Debian
# packages (docker/image/base.sh), given as BASE.

# The base of both stages: the official image, pinned by tag (tests/deploy checks the
# default; hadolint cannot check a tag held in an ARG). Another base must give the same: a
# Python 3.11 with venv as `python` on PATH, and useradd.
ARG BASE=python:3.11.14-slim-bookworm

# -- builder: the pinned, non-editable install --------------------------------------------
FROM ${BASE} AS builder

# PIP_CERT: a CA bundle for pip to trust (a TLS-intercepting proxy), when the build mounts
# one; unset, pip trusts its own. Only the builder sees it; the runtime image does not.
ARG PIP_CERT
ENV PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1 \
    PYTHONDONTWRITEBYTECODE=1

RUN python -m venv /opt/venv
WORKDIR /src

# 1. The dependencies, from the project's metadata and pins alone: a layer that a change
#    to the sources (or the README) leaves cached.
COPY constraints.txt pyproject.toml docker/requirements.py ./
RUN /opt/venv/bin/pip install --no-cache-dir -c constraints.txt pip \
    && python requirements.py pyproject.toml service >requirements.txt \
    && /opt/venv/bin/pip install --no-cache-dir -c constraints.txt -r requirements.txt

# 2. The project itself, without reinstalling its dependencies; `pip check` fails the
#    build if step 1 missed one. One COPY per source tree the project installs.
COPY README.md ./
COPY geometry/ geometry/
COPY patterns/ patterns/
COPY service/ service/
RUN /opt/venv/bin/pip install --no-cache-dir --no-deps -c constraints.txt '.[service]' \
    && /opt/venv/bin/pip check \
    && /opt/venv/bin/cleave --help >/dev/null

# -- runtime -----------------------------------------------------------------------------
FROM ${BASE} AS runtime

ARG CLEAVE_UID=10001
RUN groupadd --system --gid "${CLEAVE_UID}" cleave \
    && useradd --system --uid "${CLEAVE_UID}" --gid cleave --no-create-home \
        --home-dir /var/lib/cleave --shell /usr/sbin/nologin cleave \
    && mkdir -p /var/lib/cleave/store /var/cache/cleave/numba /opt/cleave/baked \
    && chown -R cleave:cleave /var/lib/cleave /var/cache/cleave /opt/cleave/baked

COPY --from=builder /opt/venv /opt/venv
COPY --chmod=0755 docker/entrypoint.sh /opt/cleave/
COPY --chmod=0644 docker/healthcheck.py docker/bake.py /opt/cleave/

# In a container the service listens on every interface; the store is a local directory
# by default (mount a volume there, or set CLEAVE_STORE=s3://bucket/prefix to share one
# store between replicas). NUMBA_CACHE_DIR must stay writable (numba recompiles there when
# the CPU differs from the build machine's).
ENV PATH=/opt/venv/bin:$PATH \
    PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    CLEAVE_HOST=0.0.0.0 \
    CLEAVE_PORT=8000 \
    CLEAVE_STORE=/var/lib/cleave/store \
    CLEAVE_BAKED_DIR=/opt/cleave/baked \
    NUMBA_CACHE_DIR=/var/cache/cleave/numba

USER ${CLEAVE_UID}:${CLEAVE_UID}
WORKDIR /var/lib/cleave

# Bake the built-ins as the runtime user: the built-in patterns and the sample mesh into a
# seed store, the compiled numba kernels into a cache. The entrypoint copies both into
# empty volumes, so a new container is ready in seconds. This also smoke-tests the image.
RUN NUMBA_CACHE_DIR=/opt/cleave/baked/numba python /opt/cleave/bake.py /opt/cleave/baked/store

EXPOSE 8000
VOLUME ["/var/lib/cleave/store"]

# /healthz answers once start-up (seeding, warming) is done; a cold kernel cache (another
# CPU than the build's) takes up to a minute or two on a small node, hence the start period.
HEALTHCHECK --interval=30s --timeout=5s --start-period=180s --retries=3 \
    CMD ["python", "/opt/cleave/healthcheck.py"]

ENTRYPOINT ["/opt/cleave/entrypoint.sh"]
CMD []
