#pragma once
// MJCF pieces of the practice scene (internal to src/sim; used by follower_scene_xml).
//
// Collisions, as in the bench scene, are the listed pairs only (no broadphase: with the sac's
// elements the broadphase's sort made glibc's qsort allocate in every step): each instrument's
// shaft, wrist link and blades against the table, board, liver bed, the pieces, every sac element
// and the other instrument; the pieces against the board, the table and each other. Within one
// instrument nothing touches (the blades hinge on the same axis and overlap at the clevis).
#include <string>
#include <vector>

#include "sim/practice_scene.hpp"

namespace openmaster::sim::practice_mjcf {

// Throws std::runtime_error naming the key for a value outside its range.
void validate(const PracticeConfig& c, double shaft_radius_m, double table_top_m);

// The wrist and jaw bodies, to be written inside the instrument body (frame E, shaft along z,
// its end at z = shaft_length_m). p: the arm's name prefix ("r_" or "l_").
std::string distal(const PracticeConfig& c, const std::string& p, double shaft_length_m,
                   double shaft_radius_m);
// The board, pieces, target zone, liver bed and sac (inside <worldbody>).
std::string world(const PracticeConfig& c, double table_top_m);
// The <pair> lines of the practice scene's contacts (inside <contact>), besides the bench
// scene's shaft–table and shaft–shaft pairs.
std::string contacts(const PracticeConfig& c);
// The names of the sac's element geoms.
std::vector<std::string> tissue_geoms(const PracticeConfig& c);
// The instrument drives of one arm (inside <actuator>): p+"wrist_pitch", p+"wrist_yaw",
// p+"jaw_a", p+"jaw_b" servos.
std::string actuators(const PracticeConfig& c, const std::string& p);

// Names in the generated model.
inline std::string piece_body(int k) { return "piece" + std::to_string(k); }
inline constexpr const char* kSacBody = "sac";
inline constexpr const char* kSacPrefix = "sac_";

}  // namespace openmaster::sim::practice_mjcf
