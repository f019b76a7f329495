# The slosh dashboard for a team server: `docker build -t slosh .` then `docker compose up -d` (see README).
FROM python:3.11-slim-bookworm

# NUMBA_CPU_NAME=generic: kernels compiled at build time stay valid on any x86-64 host, instead of being
# recompiled (minutes) at first use when the server's CPU differs from the build machine's.
ENV PYTHONUNBUFFERED=1 \
    PYTHONDONTWRITEBYTECODE=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    NUMBA_CACHE_DIR=/home/slosh/.cache/numba \
    SLOSH_KERNEL_DIR=/home/slosh/.cache/slosh/kernels \
    NUMBA_CPU_NAME=generic \
    SLOSH_CACHE_DIR=/data/cache \
    SLOSH_PORT=5006 \
    SLOSH_ADDRESS=0.0.0.0

RUN groupadd --system --gid 10001 slosh \
    && useradd --system --uid 10001 --gid slosh --create-home --home-dir /home/slosh --shell /usr/sbin/nologin slosh \
    && mkdir -p /data/cache /home/slosh/.cache/numba \
    && chown -R slosh:slosh /data /home/slosh/.cache

WORKDIR /srv/slosh

# Pinned dependencies first, in their own layer: editing the code does not reinstall them.
COPY docker/requirements.lock docker/requirements.lock
RUN pip install --no-cache-dir -r docker/requirements.lock

# The package is built outside the work dir, so that everything (panel, dask, the warm-up) imports the one
# installed copy and numba's cache, keyed by source path, is the same for all of them.
COPY pyproject.toml README.md /tmp/slosh-src/
COPY slosh_core/ /tmp/slosh-src/slosh_core/
RUN pip install --no-cache-dir -c docker/requirements.lock '/tmp/slosh-src[all]' \
    && pip check \
    && rm -rf /tmp/slosh-src

COPY app/ app/
COPY docker/entrypoint.sh docker/healthcheck.py docker/

# Numeric, so that Kubernetes-style runAsNonRoot checks can verify it without reading /etc/passwd.
USER 10001:10001

# Generate and compile the numba kernels now, as the app user (~2 min on 2 cores): a container's first
# request then loads them from SLOSH_KERNEL_DIR and NUMBA_CACHE_DIR in under a second.
RUN python -m slosh_core.warmup

VOLUME ["/data/cache"]
EXPOSE 5006
HEALTHCHECK --interval=30s --timeout=5s --start-period=60s --retries=3 \
    CMD ["python", "/srv/slosh/docker/healthcheck.py"]
ENTRYPOINT ["/srv/slosh/docker/entrypoint.sh"]
