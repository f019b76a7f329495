#!/usr/bin/env bash
# Make the TLS certificates of the Dask cluster in docker-compose.yml's `dask` profile (run once, on the host,
# before `docker compose --profile dask up`):
#
#   docker/dask-certs.sh [DIR]        # default docker/certs; refuses to overwrite an existing CA
#
# Writes DIR/ca.pem (a private CA, 10 years), DIR/cluster.pem and DIR/cluster-key.pem (a certificate it
# signed, 2 years), and DIR/.gitignore (so the key is never committed). The scheduler, the workers and the
# app all present cluster.pem and accept only peers signed by ca.pem: Dask's TLS with mutual authentication
# (docker-compose.yml sets DASK_DISTRIBUTED__COMM__REQUIRE_ENCRYPTION). The CA's key is deleted: to add a
# machine or renew, run the script again on an empty DIR and restart the cluster.
set -euo pipefail

dir=${1:-$(dirname "$0")/certs}
if [[ -e $dir/ca.pem ]]; then
    echo "dask-certs: $dir/ca.pem exists: remove $dir to make new certificates" >&2
    exit 64
fi
command -v openssl >/dev/null || { echo "dask-certs: needs openssl" >&2; exit 64; }
mkdir -p "$dir"
umask 077
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

openssl req -x509 -newkey rsa:3072 -nodes -sha256 -days 3650 -subj "/CN=slosh dask CA" \
    -keyout "$work/ca-key.pem" -out "$dir/ca.pem" 2>/dev/null
openssl req -newkey rsa:3072 -nodes -sha256 -subj "/CN=slosh dask cluster" \
    -keyout "$dir/cluster-key.pem" -out "$work/cluster.csr" 2>/dev/null
printf 'subjectAltName=DNS:dask-scheduler,DNS:localhost,IP:127.0.0.1\nextendedKeyUsage=serverAuth,clientAuth\n' \
    >"$work/ext.cnf"
openssl x509 -req -sha256 -days 730 -in "$work/cluster.csr" -CA "$dir/ca.pem" -CAkey "$work/ca-key.pem" \
    -set_serial "0x$(openssl rand -hex 16)" -extfile "$work/ext.cnf" -out "$dir/cluster.pem" 2>/dev/null
printf '*\n' >"$dir/.gitignore"
# The containers run as uid 10001 and read these through a read-only mount, so they are world-readable:
# other users of the host are kept out by a parent folder of mode 700 (the mount does not need it).
chmod 755 "$dir"
chmod 644 "$dir/ca.pem" "$dir/cluster.pem" "$dir/cluster-key.pem" "$dir/.gitignore"
echo "dask-certs: wrote $dir/ca.pem, $dir/cluster.pem, $dir/cluster-key.pem"
