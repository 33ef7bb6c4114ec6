# Simulation ground truth of the operator model, per hand, on /openmaster/<side>/operator/truth.
# Frame W = console world. Units: SI.

int64 stamp_ns              # simulated time, ns
uint8 side                  # 0 right, 1 left
bool holding                # the hand holds the handle
bool wants_engaged          # the operator intends to follow (pedal intention)
float64[3] hand_position    # hand target position in W, m
float64[4] hand_orientation # hand target orientation in W, quaternion x y z w
float64 grasp_target        # intended grasp, 0 ... 1
string segment              # current motion: line, circle, free, clutch, procedure, idle
