# Operator side, per hand: the clutch pedal, on /openmaster/<side>/clutch.

int64 stamp_ns        # console clock, ns (raw edges: the edge time)
uint8 side            # 0 right, 1 left
bool pedal_pressed    # raw pedal level
bool engaged          # debounced clutch output (1 = following)
