#!/usr/bin/env bash
# Install (Debian's postgresql package) and start a local PostgreSQL server with a role and a database
# for the shared-study tests, then print the URL they read from SB3_ROBUST_POSTGRES_URL. Idempotent.
# Needs root. SB3_ROBUST_PG_NO_INSTALL=1 skips the apt step. Exits non-zero when no server could start.
set -euo pipefail
user=sb3_robust
db=sb3_robust_test
port=5432
if [ -z "${SB3_ROBUST_PG_NO_INSTALL:-}" ] && ! ls /usr/lib/postgresql/*/bin/postgres >/dev/null 2>&1; then
    start=$(date +%s)
    apt-get update -qq >&2
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >&2
    echo "start_postgres: installed postgresql in $(($(date +%s) - start)) s" >&2
fi
version=$(ls /usr/lib/postgresql | sort -V | tail -n 1)
if ! pg_lsclusters -h | awk '{print $1, $2}' | grep -qx "$version main"; then
    pg_createcluster "$version" main >&2
fi
if ! pg_lsclusters -h | awk -v v="$version" '$1 == v && $2 == "main" {print $4}' | grep -q online; then
    pg_ctlcluster "$version" main start >&2
fi
port=$(pg_lsclusters -h | awk -v v="$version" '$1 == v && $2 == "main" {print $3}')
psql_() { runuser -u postgres -- psql -p "$port" -v ON_ERROR_STOP=1 -tAq "$@"; }
if [ "$(psql_ -c "SELECT 1 FROM pg_roles WHERE rolname = '$user'")" != 1 ]; then
    psql_ -c "CREATE ROLE $user LOGIN PASSWORD '$user'"
fi
if [ "$(psql_ -c "SELECT 1 FROM pg_database WHERE datname = '$db'")" != 1 ]; then
    psql_ -c "CREATE DATABASE $db OWNER $user"
fi
echo "postgresql://$user:$user@127.0.0.1:$port/$db"
