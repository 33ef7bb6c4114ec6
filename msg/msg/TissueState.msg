# The practice scene's soft sac on its liver bed (simulated follower only), on
# /openmaster/scene/tissue at 50 Hz. Frame S = the follower scene (z up). Units: SI.

int64 stamp_ns                  # simulated time, ns
float64[3] bed_center           # liver bed (ellipsoid) centre, S, m
float64[3] bed_radii            # its semi-axes, m
float64 element_radius          # radius of the sac's surface elements, m
float64 force_threshold         # the task's "too much force on tissue", N
float64 retraction_target       # the retraction task's displacement to reach, m
float64 max_displacement        # largest element displacement from rest, m
float32[] element_position      # x y z per surface element, S, m
