#pragma once
// The FR3 + coaxial instrument as a model::Chain (built programmatically from the modified-DH
// table of fr3.hpp and the FR3 link inertials of follower.md §2.1), for consumers that work with
// the generic chain algorithms (simulator set-up, gravity). Available when the model part is
// built (OPENMASTER_HAVE_MODEL); the 1 kHz controller uses the fixed-size Fr3Model instead.

#include "follower/follower_config.hpp"

#if defined(OPENMASTER_HAVE_MODEL)
#include "model/chain.hpp"

namespace openmaster::follower {

// Joints fr3_joint1..7 with set-A limits; the tool point is the instrument tip with the shaft
// frame orientation (R_ES = RotZ(mount_roll_rad)); optional instrument payload on link 7.
model::Chain make_fr3_chain(const InstrumentConfig& instrument = {},
                            double instrument_mass_kg = 0.0,
                            const core::Vec3& gravity_F = core::Vec3(0.0, 0.0, -9.81));

}  // namespace openmaster::follower
#endif
