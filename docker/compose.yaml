# A local Cleave stack: `docker compose -f docker/compose.yaml up --build`, then
# http://127.0.0.1:8000/docs. Settings come from the environment of the shell (or an
# .env file beside this one); see docs/deploy.md.
name: cleave

services:
  cleave:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: cleave:0.1.0
    ports:
      - "127.0.0.1:${CLEAVE_PUBLISH_PORT:-8000}:8000"
    environment:
      CLEAVE_HOST: 0.0.0.0
      CLEAVE_PORT: "8000"
      # A local directory (the volume below) by default; s3://bucket/prefix to use a bucket.
      CLEAVE_STORE: ${CLEAVE_STORE:-/var/lib/cleave/store}
      CLEAVE_WORKERS: ${CLEAVE_WORKERS:-0}
      NUMBA_CACHE_DIR: /var/cache/cleave/numba
      # Passed through only when set in the shell: the API key for writes and the S3 store.
      CLEAVE_API_KEY:
      CLEAVE_S3_ENDPOINT:
      CLEAVE_S3_REGION:
      CLEAVE_S3_CREATE_BUCKET:
      AWS_ACCESS_KEY_ID:
      AWS_SECRET_ACCESS_KEY:
    volumes:
      - store:/var/lib/cleave/store
      - numba-cache:/var/cache/cleave/numba
    read_only: true
    tmpfs:
      - /tmp
    security_opt:
      - no-new-privileges:true
    cap_drop:
      - ALL
    restart: unless-stopped
    stop_grace_period: 15s

volumes:
  store:
  numba-cache:
