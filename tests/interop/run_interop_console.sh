#!/bin/sh
# Runs the IDL-only subscriber (console mode) against `openmaster console --transport dds`
# (simulated devices and operator, real time) as two processes on loopback, on a per-run DDS
# domain (ROS_DOMAIN_ID) and topic namespace. Exit status: the subscriber's.
set -eu
OPENMASTER=$1
SUB=$2
COUNT=${3:-200}
ROS_DOMAIN_ID=$(( ($$ % 200) + 21 ))
export ROS_DOMAIN_ID
NS="interop_console_$$"
"$SUB" "$NS" "$COUNT" 90 console &
SUB_PID=$!
if ! "$OPENMASTER" console --devices sim --duration 3 --realtime --transport dds --dds-wait 60 \
    --namespace "$NS"; then
  kill "$SUB_PID" 2>/dev/null || true
  wait "$SUB_PID" 2>/dev/null || true
  echo "openmaster console failed" >&2
  exit 1
fi
wait "$SUB_PID"
