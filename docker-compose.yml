# The slosh dashboard for a team (see README, "Docker"):
#
#   docker compose up -d --build                                   # the app alone, on http://127.0.0.1:5006
#   docker/dask-certs.sh                                           # once: the Dask cluster's TLS certificates
#   SLOSH_SCHEDULER=tls://dask-scheduler:8786 \
#     docker compose --profile dask up -d --build --scale dask-worker=4   # sweeps on Dask workers, over TLS
#
# The dashboard is published on 127.0.0.1 only (SLOSH_BIND): put a TLS proxy in front, or set SLOSH_BIND=0.0.0.0
# together with a login (SLOSH_BASIC_AUTH or OAuth); the entry point refuses a non-loopback SLOSH_BIND without
# one unless SLOSH_ALLOW_NO_AUTH=1. The Dask scheduler and workers talk TLS with mutual authentication
# (certificates from docker/dask-certs.sh, mounted read-only): no container without the cluster's key can
# submit work, which on a Dask cluster means running arbitrary code.
#
# Settings come from the shell or an `.env` file next to this one (SLOSH_ALLOW_WS_ORIGIN, SLOSH_BASIC_AUTH,
# PANEL_COOKIE_SECRET, ...); docker/entrypoint.sh documents each.

x-dask-tls: &dask-tls
  # Dask's own configuration (dask.config reads DASK_* variables): TLS on every connection, both sides
  # authenticated by the cluster's CA.
  DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION: "True"
  DASK_DISTRIBUTED__COMM__TLS__CA_FILE: /run/dask-certs/ca.pem
  DASK_DISTRIBUTED__COMM__TLS__SCHEDULER__CERT: /run/dask-certs/cluster.pem
  DASK_DISTRIBUTED__COMM__TLS__SCHEDULER__KEY: /run/dask-certs/cluster-key.pem
  DASK_DISTRIBUTED__COMM__TLS__WORKER__CERT: /run/dask-certs/cluster.pem
  DASK_DISTRIBUTED__COMM__TLS__WORKER__KEY: /run/dask-certs/cluster-key.pem
  DASK_DISTRIBUTED__COMM__TLS__CLIENT__CERT: /run/dask-certs/cluster.pem
  DASK_DISTRIBUTED__COMM__TLS__CLIENT__KEY: /run/dask-certs/cluster-key.pem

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
      - "${SLOSH_BIND:-127.0.0.1}:${SLOSH_PUBLISH:-5006}:5006"
    environment:
      <<: *dask-tls
      SLOSH_BIND: ${SLOSH_BIND:-127.0.0.1}
      SLOSH_ALLOW_NO_AUTH: ${SLOSH_ALLOW_NO_AUTH:-}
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
      - ./docker/certs:/run/dask-certs:ro

  dask-scheduler:
    <<: *slosh-image
    profiles: [dask]
    command: ["dask", "scheduler", "--protocol", "tls", "--port", "8786", "--dashboard-address", ":8787"]
    environment:
      <<: *dask-tls
    volumes:
      - ./docker/certs:/run/dask-certs:ro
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
    command: ["dask", "worker", "tls://dask-scheduler:8786", "--nthreads", "1"]
    depends_on:
      - dask-scheduler
    environment:
      <<: *dask-tls
      SLOSH_CACHE_DIR: /data/cache
    volumes:
      - slosh-cache:/data/cache
      - ./docker/certs:/run/dask-certs:ro
    healthcheck:
      disable: true

volumes:
  slosh-cache:
