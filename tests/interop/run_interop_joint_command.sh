#!/bin/sh
# A real session as processes on loopback, with the IDL-only subscriber on the follower's command
# topics (issue 21): `openmaster robot-sim --endpoint ros2_joint` (the simulated dual FR3: joint
# states out, JointState commands in) → `openmaster follower --endpoint ros2_joint` with the
# given command_type → interop_joint_command_subscriber, driven by `openmaster console
# --transport dds` (bench scenario, 4 s). For float64_multi_array and joint_trajectory the
# subscriber re-sends each decoded command as JointState to robot-sim (what a ros2_control
# controller would execute), so the arms follow the commands in every case.
# Per command type the follower's YAML varies what the subscriber must see:
#   joint_state          send_velocity true,  1 kHz, jaw 1.0 (open) .. 0.0 (closed) rad
#   float64_multi_array                       1 kHz, jaw 0.8 .. -0.2 rad
#   joint_trajectory     send_velocity false, 500 Hz (time_from_start 2 ms), jaw 0.0 .. 1.2 rad
# COMMAND_TYPE crtk runs the crtk endpoint instead (robot-sim --endpoint crtk: a CRTK arm with
# its own RCM; follower --endpoint crtk, jaw 0.9 .. -0.1 rad, disable_on_exit) with the
# subscriber on servo_cp, jaw/servo_jp and state_command (--type crtk_session).
# Its own DDS domain (221..232, above the other interop tests' range) and topics named after
# this process, so concurrent runs do not meet. Exit status 0: the subscriber's checks passed,
# every process exited cleanly, and both hands engaged.
# Usage: run_interop_joint_command.sh OPENMASTER SUBSCRIBER COMMAND_TYPE
set -eu
OM=$1
SUB=$2
TYPE=$3
case "$TYPE" in
  joint_state) IDX=0 VEL=true RATE=1000 PERIOD=1000000 JOPEN=1.0 JCLOSED=0.0 ;;
  float64_multi_array) IDX=1 VEL=true RATE=1000 PERIOD=1000000 JOPEN=0.8 JCLOSED=-0.2 ;;
  joint_trajectory) IDX=2 VEL=false RATE=500 PERIOD=2000000 JOPEN=0.0 JCLOSED=1.2 ;;
  crtk) IDX=0 VEL=false RATE=1000 PERIOD=1000000 JOPEN=0.9 JCLOSED=-0.1 ;;
  *) echo "unknown command type $TYPE" >&2; exit 2 ;;
esac
ENDPOINT=ros2_joint
[ "$TYPE" = crtk ] && ENDPOINT=crtk
DOMAIN=$((221 + ($$ % 4) * 3 + IDX))
ROS_DOMAIN_ID=$DOMAIN
export ROS_DOMAIN_ID
NS="jcmd_$$"
ROOT="/itest_$$"
DIR=$(mktemp -d "${TMPDIR:-/tmp}/om_interop_jcmd.XXXXXX")
SUB_PID=""
RS_PID=""
FO_PID=""
cleanup() {
  for p in $FO_PID $SUB_PID $RS_PID; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$DIR"
}
trap cleanup EXIT

CMD_TOPIC="$ROOT/<side>/joint_command"
FB_TOPIC="$ROOT/<side>/joint_states"
ROBOT_CMD="$CMD_TOPIC"
RELAY=""
if [ "$TYPE" = float64_multi_array ] || [ "$TYPE" = joint_trajectory ]; then
  ROBOT_CMD="$ROOT/<side>/relayed_command"
  RELAY="--relay $ROBOT_CMD"
fi
write_yaml() {  # file command_topic
  if [ "$ENDPOINT" = crtk ]; then
    cat >"$1" <<EOF
crtk:
  namespace_right: $ROOT/right
  namespace_left: $ROOT/left
  jaw_open_rad: $JOPEN
  jaw_closed_rad: $JCLOSED
  disable_on_exit: true
EOF
    return 0
  fi
  cat >"$1" <<EOF
ros2_joint:
  command_topic: $2
  command_type: $TYPE
  feedback_topic: $FB_TOPIC
  jaw_open_rad: $JOPEN
  jaw_closed_rad: $JCLOSED
  send_velocity: $VEL
  publish_rate_hz: $RATE
EOF
}
write_yaml "$DIR/follower.yaml" "$CMD_TOPIC"
write_yaml "$DIR/robot.yaml" "$ROBOT_CMD"

dump() {
  for f in robot follower console subscriber; do
    [ -f "$DIR/$f.log" ] && { echo "---- $f.log (tail)"; tail -n 40 "$DIR/$f.log"; }
  done
  return 0
}
wait_line() {  # file text timeout_s
  n=0
  while ! grep -q "$2" "$1" 2>/dev/null; do
    n=$((n + 1))
    if [ "$n" -gt $(($3 * 10)) ]; then
      echo "no '$2' in $1 within $3 s" >&2
      dump
      exit 1
    fi
    sleep 0.1
  done
}

# The subscriber relays the commands to robot-sim (float64_multi_array, joint_trajectory): it is
# part of the loop, so it runs real-time like the other processes where the machine allows it
# (a time-shared relay on a loaded machine lagged the arm into feedback_frozen holds).
RT=""
if command -v chrt >/dev/null 2>&1 && chrt -f 20 true 2>/dev/null; then RT="chrt -f 20"; fi
if [ "$ENDPOINT" = crtk ]; then
  $RT "$SUB" --type crtk_session --topic "$ROOT/<side>" --min-count 200 --timeout 80 \
    --jaw-open "$JOPEN" --jaw-closed "$JCLOSED" --min-motion 0.001 >"$DIR/subscriber.log" 2>&1 &
else
  # shellcheck disable=SC2086  # RELAY is two words or none; RT is a command prefix or none
  $RT "$SUB" --type "$TYPE" --topic "$CMD_TOPIC" $RELAY --min-count 200 --timeout 80 \
    --velocity "$( [ "$VEL" = true ] && echo yes || echo no)" --jaw-open "$JOPEN" \
    --jaw-closed "$JCLOSED" --period-ns "$PERIOD" --min-motion 0.005 >"$DIR/subscriber.log" 2>&1 &
fi
SUB_PID=$!
wait_line "$DIR/subscriber.log" "reading rt$ROOT/left" 30
"$OM" robot-sim --endpoint "$ENDPOINT" --config "$DIR/robot.yaml" --duration 0 --domain "$DOMAIN" \
  --rt-priority 20 >"$DIR/robot.log" 2>&1 &
RS_PID=$!
wait_line "$DIR/robot.log" "robot-sim: endpoint $ENDPOINT" 60
"$OM" follower --endpoint "$ENDPOINT" --config "$DIR/follower.yaml" --duration 0 \
  --domain "$DOMAIN" --namespace "$NS" --rt-priority 20 >"$DIR/follower.log" 2>&1 &
FO_PID=$!
wait_line "$DIR/follower.log" "follower: 1 kHz" 60
if ! "$OM" console --devices sim --scenario bench --duration 4 --seed 5 --transport dds \
    --realtime --dds-wait 60 --domain "$DOMAIN" --namespace "$NS" --rt-priority 10 \
    >"$DIR/console.log" 2>&1; then
  echo "openmaster console failed" >&2
  dump
  exit 1
fi
sleep 0.3
status=0
kill -TERM "$FO_PID" 2>/dev/null || true
wait "$FO_PID" || { echo "follower exited with $?" >&2; status=1; }
FO_PID=""
kill -TERM "$SUB_PID" 2>/dev/null || true
wait "$SUB_PID" || { echo "subscriber failed ($?)" >&2; status=1; }
SUB_PID=""
kill -TERM "$RS_PID" 2>/dev/null || true
wait "$RS_PID" || { echo "robot-sim exited with $?" >&2; status=1; }
RS_PID=""
# Both hands engaged; per arm the subscriber got no more commands than the follower sent, and
# robot-sim executed commands (ros2_joint: its own JointState input, the follower's or the
# relayed ones, none malformed; crtk: servo_cp, none with stamp 0).
if [ "$ENDPOINT" = crtk ]; then
  SENT_RE="endpoint crtk: \([0-9]*\) servo_cp sent"
  GOT_RE="\([0-9]*\) servo_cp,"
  APPLIED_RE="servo_cp \([0-9]*\) applied, \([0-9]*\) invalid"
else
  SENT_RE="endpoint ros2_joint: \([0-9]*\) commands sent"
  GOT_RE="\([0-9]*\) commands;"
  APPLIED_RE="commands \([0-9]*\) applied, \([0-9]*\) malformed"
fi
for hand in right left; do
  if ! grep -q "hand=$hand state=engaged" "$DIR/follower.log"; then
    echo "the $hand hand never engaged" >&2
    status=1
  fi
  sent=$(sed -n "s/^ *$hand *: $SENT_RE.*/\1/p" "$DIR/follower.log")
  got=$(sed -n "s/^$hand: $GOT_RE.*/\1/p" "$DIR/subscriber.log")
  applied=$(sed -n "s/^ *$hand *: $APPLIED_RE.*/\1 \2/p" "$DIR/robot.log")
  echo "$hand: follower sent ${sent:-?} commands, the IDL-only subscriber decoded ${got:-?}," \
    "robot-sim applied ${applied:-?} (applied, malformed or invalid)"
  if [ -z "$sent" ] || [ -z "$got" ] || [ "$got" -gt "$sent" ]; then
    echo "$hand: decoded more commands than were sent, or a count is missing" >&2
    status=1
  fi
  # shellcheck disable=SC2086  # split "applied malformed" into $1 $2
  set -- $applied
  if [ "$#" -ne 2 ] || [ "$1" -eq 0 ] || [ "$2" -ne 0 ]; then
    echo "$hand: robot-sim applied no command, or some were malformed / invalid" >&2
    status=1
  fi
done
echo "---- $TYPE: subscriber"
cat "$DIR/subscriber.log"
echo "---- follower (endpoint figures)"
grep -E "endpoint $ENDPOINT|state=engaged|state=fault" "$DIR/follower.log" | head -n 20 || true
if [ "$status" -ne 0 ]; then dump; fi
exit "$status"
