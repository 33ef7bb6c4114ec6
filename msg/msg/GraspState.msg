# Operator side, per hand: the grasp sensor, raw and normalised, on /openmaster/<side>/grasp.

int64 stamp_ns        # console clock at arrival, ns
uint8 side            # 0 right, 1 left
bool ok               # stream fresh and in range
float64 raw_deg       # sensor shaft angle in [0, 360), deg
float64 unwrapped_deg # cumulative angle across the 0/360 seam, deg
float64 grasp         # normalised grasp, 0 open ... 1 closed
