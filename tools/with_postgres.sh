#!/usr/bin/env bash
# Runs a command against a throw-away PostgreSQL 15 cluster: pg_virtualenv
# (postgresql-common) creates it in a temporary directory, exports PGHOST,
# PGPORT, PGUSER, PGPASSWORD and PGDATABASE to the command, and drops the
# cluster when the command ends, so nothing is left running. The command also
# sees GRAINFLOW_TEST_POSTGRES=1 (tests/test_store.cpp then runs its cases on
# the server) and PG_CLUSTER, the cluster's "15/name" for pg_ctlcluster.
#   tools/with_postgres.sh build/test_store -tse=sqlite
set -euo pipefail
# As root, pg_virtualenv needs -t to keep the cluster out of /etc and /var.
temporary=()
[[ $(id -u) == 0 ]] && temporary=(-t)
exec pg_virtualenv "${temporary[@]}" -o fsync=off -o max_connections=200 \
  env GRAINFLOW_TEST_POSTGRES=1 bash -c 'export PG_CLUSTER=$(pg_lsclusters -h | awk -v p="$PGPORT" "\$3 == p {print \$1 \"/\" \$2}"); exec "$@"' with_postgres "$@"
