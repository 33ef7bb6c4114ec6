# Patient side -> console, per hand, at the endpoint adapter's rate, on
# /openmaster/<side>/follower_state (display and logging only; never used for control).
# Frames: F = follower base, I = instrument tip. Units: SI. XCDR1 body: 104 bytes, no padding.

int64 stamp_ns              # follower steady clock, ns
int64 last_master_stamp_ns  # stamp_ns of the last accepted MasterState (sender clock), ns
uint32 seq                  # +1 per sample, per hand
uint32 last_master_seq      # seq of the last accepted MasterState
uint8 side                  # 0 right, 1 left
uint8 state                 # adapter state, STATE_* below
uint8 reason                # why the follower holds, REASON_* below (REASON_NONE = following)
uint8 version               # layout version, 1
uint32 reserved             # zero
float64[3] tip              # measured instrument tip p_FI in F, m
float64[3] target           # current tip target in F, m
float64 roll                # measured instrument roll about the shaft axis, rad
float64 jaw                 # jaw aperture command, 0 open ... 1 closed
float64 rcm_deviation       # distance of the shaft line from the trocar point, m

uint8 STATE_DISABLED=0
uint8 STATE_RELEASED=1
uint8 STATE_ENGAGED=2
uint8 STATE_FAULT=3

uint8 REASON_NONE=0
uint8 REASON_DISABLED=1
uint8 REASON_RELEASED=2
uint8 REASON_STALE=3
uint8 REASON_INVALID_FLAGS=4
uint8 REASON_DECODE_ERROR=5
uint8 REASON_SEQUENCE_GAP=6
uint8 REASON_JUMP=7
uint8 REASON_WORKSPACE=8
uint8 REASON_INSERTION_DEPTH=9
uint8 REASON_FOLLOWER_FAULT=10
uint8 REASON_ESTOP=11
uint8 REASON_NEEDS_REENGAGE=12

uint8 VERSION=1
