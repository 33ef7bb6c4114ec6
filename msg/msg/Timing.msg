# Per MasterState sample, per hand: the stamps along the path from sampling to target update, on
# /openmaster/<side>/timing. All ns. Console and follower stamps share one clock only when both
# run in one process or on one host (simulation, loopback); across hosts compare within a side.

uint32 seq                 # MasterState.seq
uint8 side                 # 0 right, 1 left
int64 sampled_ns           # MasterState.stamp_ns (console clock)
int64 published_ns         # console: handed to the transport
int64 received_ns          # follower: decoded and validated
int64 target_updated_ns    # follower: the ToolTarget from this sample was computed (-1: none)
