# The slosh dashboard for a team (see README, "Docker"):
#
#   docker compose up -d --build                                   # the app alone, sweeps in the app's own processes
#   SLOSH_SCHEDULER=tcp://dask-scheduler:8786 \
#     docker compose --profile dask up -d --build --scale dask-worker=4   # sweeps on Dask workers
#
# Settings come from the shell or an `.env` file next to this one (SLOSH_ALLOW_WS_ORIGIN, SLOSH_BASIC_AUTH,
# PANEL_COOKIE_SECRET, ...); docker/entrypoint.sh documents each.

x-slosh-image: &slosh-image
  # All three services build (from cache after the first) and run the same image.
  build: .
  image: slosh:${SLOSH_IMAGE_TAG:-latest}
  # tini as PID 1: forwards `docker stop` to panel and to Dask's child processes and reaps them.
  init: true
  restart: unless-stopped

services:
  app:
    <<: *slosh-image
    ports:
      - "${SLOSH_PUBLISH:-5006}:5006"
    environment:
      SLOSH_ALLOW_WS_ORIGIN: ${SLOSH_ALLOW_WS_ORIGIN:-localhost:${SLOSH_PUBLISH:-5006}}
      SLOSH_NUM_PROCS: ${SLOSH_NUM_PROCS:-1}
      SLOSH_NUM_THREADS: ${SLOSH_NUM_THREADS:-}
      SLOSH_BASIC_AUTH: ${SLOSH_BASIC_AUTH:-}
      PANEL_COOKIE_SECRET: ${PANEL_COOKIE_SECRET:-}
      PANEL_OAUTH_PROVIDER: ${PANEL_OAUTH_PROVIDER:-}
      PANEL_OAUTH_KEY: ${PANEL_OAUTH_KEY:-}
      PANEL_OAUTH_SECRET: ${PANEL_OAUTH_SECRET:-}
      PANEL_OAUTH_REDIRECT_URI: ${PANEL_OAUTH_REDIRECT_URI:-}
      PANEL_OAUTH_ENCRYPTION: ${PANEL_OAUTH_ENCRYPTION:-}
      SLOSH_SCHEDULER: ${SLOSH_SCHEDULER:-}
    volumes:
      - slosh-cache:/data/cache

  dask-scheduler:
    <<: *slosh-image
    profiles: [dask]
    command: ["dask", "scheduler", "--port", "8786", "--dashboard-address", ":8787"]
    ports:
      - "127.0.0.1:8787:8787"
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8787/health', timeout=4)"]
      interval: 30s
      timeout: 5s
      start_period: 30s

  dask-worker:
    <<: *slosh-image
    profiles: [dask]
    # One thread per worker process: sweeps are CPU-bound; add workers with `--scale dask-worker=N`.
    command: ["dask", "worker", "tcp://dask-scheduler:8786", "--nthreads", "1"]
    depends_on:
      - dask-scheduler
    environment:
      SLOSH_CACHE_DIR: /data/cache
    volumes:
      - slosh-cache:/data/cache
    healthcheck:
      disable: true

volumes:
  slosh-cache:
