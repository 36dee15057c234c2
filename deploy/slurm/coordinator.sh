#!/usr/bin/env bash
# Start the garmentfarm coordinator on a login or service node of a Slurm cluster (in tmux/screen, or under
# nohup). It writes the URL the workers use to $GARMENTFARM_SHARED/coordinator.url and, when missing, a
# fresh token to $GARMENTFARM_SHARED/token (mode 0600); it exits when the run is complete. Run it again to
# resume a stopped run. See deploy/README.md.
set -euo pipefail

: "${GARMENTFARM_BIN:=garmentfarm}"
: "${GARMENTFARM_CONFIG:?set GARMENTFARM_CONFIG to the dataset config (JSON)}"
: "${GARMENTFARM_DATA:?set GARMENTFARM_DATA to the dataset folder}"
: "${GARMENTFARM_SHARED:?set GARMENTFARM_SHARED to a folder every compute node can read}"
: "${GARMENTFARM_TOKEN_FILE:=$GARMENTFARM_SHARED/token}"
: "${GARMENTFARM_PORT:=50051}"
: "${GARMENTFARM_LISTEN_HOST:=0.0.0.0}"
: "${GARMENTFARM_ADVERTISE:=$(hostname -f)}"

mkdir -p "$GARMENTFARM_SHARED"
if [ ! -s "$GARMENTFARM_TOKEN_FILE" ]; then
  (umask 077 && od -An -N24 -tx1 /dev/urandom | tr -d ' \n' >"$GARMENTFARM_TOKEN_FILE")
fi
echo "http://${GARMENTFARM_ADVERTISE}:${GARMENTFARM_PORT}" >"$GARMENTFARM_SHARED/coordinator.url"

exec "$GARMENTFARM_BIN" --log-format json coordinator \
  --config "$GARMENTFARM_CONFIG" \
  --data "$GARMENTFARM_DATA" \
  --listen "${GARMENTFARM_LISTEN_HOST}:${GARMENTFARM_PORT}" \
  --token-file "$GARMENTFARM_TOKEN_FILE" \
  --exit-when-done
