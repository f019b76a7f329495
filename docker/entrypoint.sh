#!/usr/bin/env bash
# Container entry point: builds the `panel serve app` command line from SLOSH_* variables, then execs it
# (exec, so that panel gets SIGTERM from `docker stop` and its exit status is the container's).
#
#   SLOSH_PORT=5006                port to listen on
#   SLOSH_ADDRESS=127.0.0.1        address to listen on (the image sets 0.0.0.0: Docker's port publishing
#                                  needs it; where the port is published is SLOSH_BIND's business)
#   SLOSH_BIND=                    the host address Docker publishes the port on (docker-compose.yml passes
#                                  it; default 127.0.0.1 there). Empty: SLOSH_ADDRESS is what is exposed
#   SLOSH_ALLOW_NO_AUTH=           1: serve without a login on a non-loopback address. Without it the
#                                  entry point refuses to expose an unauthenticated dashboard (no
#                                  SLOSH_BASIC_AUTH, no PANEL_OAUTH_PROVIDER) beyond this host
#   SLOSH_ALLOW_WS_ORIGIN=         comma list of HOST[:PORT] the page may be loaded from (one
#                                  --allow-websocket-origin each); empty: Bokeh's default, localhost:PORT only
#   SLOSH_NUM_PROCS=1              worker processes (0: one per CPU); >1 has no session affinity, see README
#   SLOSH_NUM_THREADS=             threads per process for callbacks (0: Panel's default pool); empty: none
#   SLOSH_CACHE_DIR=./cache        results cache (the image sets /data/cache, a volume); created if missing
#   SLOSH_BASIC_AUTH=              a password, or the path to a JSON file {"user": "password", ...};
#                                  needs PANEL_COOKIE_SECRET. Changing it does not end sessions already logged
#                                  in: change PANEL_COOKIE_SECRET too.
#   SLOSH_SCHEDULER=               Dask scheduler address for sweeps (read by the app, passed through)
#   PANEL_OAUTH_PROVIDER, PANEL_OAUTH_KEY, PANEL_OAUTH_SECRET, PANEL_OAUTH_REDIRECT_URI,
#   PANEL_OAUTH_ENCRYPTION, PANEL_COOKIE_SECRET: read by Panel itself (OAuth instead of basic auth).
#   SLOSH_DRY_RUN=1                print the command, one argument per line, instead of running it
#
# Arguments starting with "-" are appended to `panel serve` (e.g. --admin, --prefix /slosh, --use-xheaders).
# A first argument that is not an option is run as a command instead, e.g. `dask scheduler` (docker-compose.yml).
set -euo pipefail

die() {
    echo "entrypoint: $*" >&2
    exit 64
}

if [[ $# -gt 0 && $1 != -* ]]; then
    exec "$@"
fi

port=${SLOSH_PORT:-5006}
address=${SLOSH_ADDRESS:-127.0.0.1}
num_procs=${SLOSH_NUM_PROCS:-1}
num_threads=${SLOSH_NUM_THREADS:-}
cache_dir=${SLOSH_CACHE_DIR:-./cache}
basic_auth=${SLOSH_BASIC_AUTH:-}

if ! [[ $port =~ ^[0-9]{1,5}$ ]] || ((10#$port < 1 || 10#$port > 65535)); then
    die "SLOSH_PORT=$port: must be an integer from 1 to 65535"
fi
[[ $num_procs =~ ^[0-9]{1,3}$ ]] || die "SLOSH_NUM_PROCS=$num_procs: must be an integer ≥ 0 (0: one per CPU)"
[[ -z $num_threads || $num_threads =~ ^[0-9]{1,3}$ ]] ||
    die "SLOSH_NUM_THREADS=$num_threads: must be empty or an integer ≥ 0 (0: Panel's default pool)"
[[ -z ${PANEL_NUM_THREADS:-} ]] || die "PANEL_NUM_THREADS is set: use SLOSH_NUM_THREADS instead"
# Panel lower-cases PANEL_BASIC_AUTH (panel/config.py, 1.9), so a password from it never matches.
[[ -z ${PANEL_BASIC_AUTH:-} ]] || die "PANEL_BASIC_AUTH is set: use SLOSH_BASIC_AUTH instead"

args=(serve app --address "$address" --port "$((10#$port))" --liveness --num-procs "$num_procs")

IFS=',' read -r -a origins <<<"${SLOSH_ALLOW_WS_ORIGIN:-}"
for origin in "${origins[@]}"; do
    origin=${origin//[[:space:]]/}
    [[ -z $origin ]] || args+=(--allow-websocket-origin "$origin")
done

[[ -z $num_threads ]] || args+=(--num-threads "$num_threads")

if [[ -n $basic_auth && -n ${PANEL_OAUTH_PROVIDER:-} ]]; then
    die "SLOSH_BASIC_AUTH and PANEL_OAUTH_PROVIDER are both set: choose one way to log in"
fi
if [[ -n $basic_auth || -n ${PANEL_OAUTH_PROVIDER:-} ]]; then
    [[ -n ${PANEL_COOKIE_SECRET:-} ]] ||
        die "PANEL_COOKIE_SECRET is empty: logins need a secret to sign cookies (e.g. \`panel secret\`)"
fi
[[ -z ${SLOSH_ALLOW_NO_AUTH:-} || $SLOSH_ALLOW_NO_AUTH == 1 ]] ||
    die "SLOSH_ALLOW_NO_AUTH=$SLOSH_ALLOW_NO_AUTH: must be empty or 1"
# Who can reach the dashboard: the host address Docker publishes on (SLOSH_BIND), else where panel listens.
exposed=${SLOSH_BIND:-$address}
if [[ -z $basic_auth && -z ${PANEL_OAUTH_PROVIDER:-} && ${SLOSH_ALLOW_NO_AUTH:-} != 1 ]] &&
    ! [[ $exposed =~ ^(127\.[0-9]+\.[0-9]+\.[0-9]+|::1|\[::1\]|localhost)$ ]]; then
    die "refusing to serve without a login on $exposed (not a loopback address): set SLOSH_BASIC_AUTH (or" \
        "PANEL_OAUTH_PROVIDER) and PANEL_COOKIE_SECRET, publish on 127.0.0.1 (SLOSH_BIND), or set SLOSH_ALLOW_NO_AUTH=1"
fi

if [[ -n $basic_auth ]]; then
    # Panel takes any value that is not an existing file as the password: a mistyped path must not become one.
    if [[ $basic_auth == */* || $basic_auth == *.json ]]; then
        [[ -r $basic_auth ]] || die "SLOSH_BASIC_AUTH=$basic_auth: no readable credentials file there"
        python -c 'import json, sys; d = json.load(open(sys.argv[1])); assert isinstance(d, dict) and d' \
            "$basic_auth" 2>/dev/null ||
            die "SLOSH_BASIC_AUTH=$basic_auth: not a JSON object {\"user\": \"password\", ...}"
    fi
    args+=(--basic-auth "$basic_auth")
fi

if ! mkdir -p "$cache_dir" 2>/dev/null || [[ ! -w $cache_dir ]]; then
    die "SLOSH_CACHE_DIR=$cache_dir: not a writable directory (is the volume owned by uid $(id -u)?)"
fi
export SLOSH_CACHE_DIR=$cache_dir

if [[ -n ${SLOSH_DRY_RUN:-} ]]; then
    printf '%s\n' panel "${args[@]}" "$@"
    exit 0
fi
exec panel "${args[@]}" "$@"
