#!/bin/sh
# Runs the IDL-only subscriber (--type crtk) and the CRTK test publisher (link/crtk_topics.hpp) as
# two processes on loopback, on a per-run DDS domain (ROS_DOMAIN_ID) and topic prefix. Exit
# status: the subscriber's.
set -eu
PUB=$1
SUB=$2
COUNT=${3:-200}
ROS_DOMAIN_ID=$(( ($$ % 200) + 21 ))
export ROS_DOMAIN_ID
PREFIX="/interop_crtk_$$/PSM1"
# The subscriber creates this file once its readers have matched the publisher's writers; the
# publisher sends its first sample only then.
OPENMASTER_INTEROP_READY=$(mktemp -u "${TMPDIR:-/tmp}/om_interop_ready.XXXXXX")
export OPENMASTER_INTEROP_READY
trap 'rm -f "$OPENMASTER_INTEROP_READY"' EXIT
"$SUB" --type crtk --topic "$PREFIX" --min-count "$COUNT" --timeout 30 &
SUB_PID=$!
if ! "$PUB" "$PREFIX" "$COUNT"; then
  kill "$SUB_PID" 2>/dev/null || true
  wait "$SUB_PID" 2>/dev/null || true
  echo "publisher failed" >&2
  exit 1
fi
wait "$SUB_PID"
