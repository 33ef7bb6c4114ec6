# Patient side, per hand: the endpoint adapter's target for the RCM controller, on
# /openmaster/<side>/tool_target. Frame F = follower base, I = instrument tip. Units: SI.

int64 stamp_ns          # adapter clock when the target was computed, ns
int64 source_stamp_ns   # stamp_ns of the MasterState it came from (sender clock), ns
uint32 source_seq       # seq of the MasterState it came from
uint8 side              # 0 right, 1 left
bool hold               # true: hold at the measured pose; tip and roll are not a target
float64[3] tip          # p_FI: instrument tip target in F, m
float64 roll            # instrument roll about the shaft axis, rad
float64 jaw             # jaw aperture command, 0 open ... 1 closed
