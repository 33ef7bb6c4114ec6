# The practice scene's pieces and their board (simulated follower only), on
# /openmaster/scene/objects at 50 Hz. Frame S = the follower scene (z up). Units: SI.
# The static geometry travels with every message, so a viewer needs nothing else to draw it.

int64 stamp_ns                  # simulated time, ns
float64[3] board_center         # board top centre, S, m
float64[2] board_half_size      # board half extents x, y, m
float64[2] target_center        # target zone centre on the board (x, y), S, m
float64 target_radius           # target zone radius, m
float64 piece_half_size         # cube half-edge, m
float64[] piece_position        # x y z per piece (centre), S, m
float64[] piece_orientation     # x y z w per piece, S
bool[] piece_in_target          # per piece: centre over the target zone, resting on the board
