#pragma once
// The practice scene of the simulated follower (a familiarization scene a person can train in,
// like the paper's Isaac Sim branch, on MuJoCo 2.2.2): articulated instruments with a 2-DoF
// distal wrist and two jaws, a soft gallbladder-like sac on a rigid liver bed, and small rigid
// pieces on a board with a target zone. Off by default: the bench scene is unchanged.
//
// Instrument (frame E = flange, z along the shaft; the shaft ends at the RCM controller's tip I):
//   I ── wrist pitch (hinge about E x) ── wrist_link_m ── wrist yaw (hinge about E y) ── jaws.
// The two jaws hinge about the yaw axis too (an EndoWrist-like grasper): jaw a opens towards +x,
// jaw b towards −x. A jaw's angle is 0 where the two inner faces meet; a command of 0 (closed)
// pinches whatever is between them with the jaw drive's torque limit (the grasp is held by contact
// friction only, nothing is welded). Every instrument joint is a position servo with a torque
// limit and damping, so its speed is bounded: its top speed is the torque limit over the damping.
//
// Units SI, angles rad; positions in the scene frame S (z up; the bench scene's table top at
// 0.75 m, and the board stands on the table).
#include <array>
#include <string>

namespace openmaster::sim {

struct PracticeInstrumentConfig {
  double wrist_link_m = 0.009;       // pitch axis → yaw axis, m
  double wrist_pitch_max_rad = 1.2;  // |pitch| limit, rad
  double wrist_yaw_max_rad = 1.2;    // |yaw| limit, rad
  double jaw_length_m = 0.02;        // jaw blade along z, m
  double jaw_half_width_m = 0.0022;  // blade half-width (y), m
  double jaw_half_thickness_m = 0.0008;
  double jaw_open_max_rad = 0.52;    // each jaw's widest opening (≈ 60° between the jaws), rad
  double jaw_close_min_rad = -0.05;  // each jaw's closing limit (the blades overlap 1 mm), rad
  double jaw_mass_kg = 0.002;        // per blade, kg
  // Drives: position servo kp, torque limit, joint damping and reflected (armature) inertia.
  double wrist_kp_nm_per_rad = 1.5;
  double wrist_tau_max_nm = 0.25;
  double wrist_damping_nms = 0.06;
  double wrist_armature = 2e-4;  // kg·m²
  double jaw_kp_nm_per_rad = 1.0;
  double jaw_tau_max_nm = 0.04;    // ≈ 2.5-3 N of pinch per blade 13-16 mm from the hinge
  double jaw_damping_nms = 0.016;  // top speed tau_max / damping = 2.5 rad/s
  double jaw_armature = 1e-4;      // kg·m²
  double jaw_friction = 1.0;       // sliding friction of the blades' faces
  template <class V>
  void visit(V& v) {
    v("wrist_link_m", wrist_link_m);
    v("wrist_pitch_max_rad", wrist_pitch_max_rad);
    v("wrist_yaw_max_rad", wrist_yaw_max_rad);
    v("jaw_length_m", jaw_length_m);
    v("jaw_half_width_m", jaw_half_width_m);
    v("jaw_half_thickness_m", jaw_half_thickness_m);
    v("jaw_open_max_rad", jaw_open_max_rad);
    v("jaw_close_min_rad", jaw_close_min_rad);
    v("jaw_mass_kg", jaw_mass_kg);
    v("wrist_kp_nm_per_rad", wrist_kp_nm_per_rad);
    v("wrist_tau_max_nm", wrist_tau_max_nm);
    v("wrist_damping_nms", wrist_damping_nms);
    v("wrist_armature", wrist_armature);
    v("jaw_kp_nm_per_rad", jaw_kp_nm_per_rad);
    v("jaw_tau_max_nm", jaw_tau_max_nm);
    v("jaw_damping_nms", jaw_damping_nms);
    v("jaw_armature", jaw_armature);
    v("jaw_friction", jaw_friction);
  }
};

// Small rigid pieces on a raised board, and the zone they are to be placed in.
struct PracticeObjectsConfig {
  int count = 3;
  std::array<double, 3> board_center_m{0.06, -0.045, 0.80};  // board top centre, S, m
  std::array<double, 2> board_half_size_m{0.045, 0.04};      // x, y, m
  std::array<double, 2> first_position_m{0.045, -0.065};     // first piece on the board, S, m
  std::array<double, 2> spacing_m{0.0, 0.022};               // between pieces (x, y), m
  double half_size_m = 0.004;                                // cube half-edge, m
  double mass_kg = 0.004;
  double friction = 1.0;
  std::array<double, 2> target_center_m{0.085, -0.03};  // target zone on the board (x, y), S, m
  double target_radius_m = 0.015;
  template <class V>
  void visit(V& v) {
    v("count", count);
    v("board_center_m", board_center_m);
    v("board_half_size_m", board_half_size_m);
    v("first_position_m", first_position_m);
    v("spacing_m", spacing_m);
    v("half_size_m", half_size_m);
    v("mass_kg", mass_kg);
    v("friction", friction);
    v("target_center_m", target_center_m);
    v("target_radius_m", target_radius_m);
  }
};

// The soft sac: a MuJoCo ellipsoid composite (surface spheres on radial slides, neighbours
// coupled, volume kept by a tendon; follower.md §5.6) sitting on a rigid liver bed.
struct PracticeTissueConfig {
  bool enabled = true;
  std::array<double, 3> bed_center_m{0.07, 0.06, 0.775};  // liver bed (ellipsoid), S, m
  std::array<double, 3> bed_radii_m{0.045, 0.04, 0.025};
  std::array<double, 3> sac_center_m{0.07, 0.06, 0.812};  // sac centre, S, m
  std::array<int, 3> count{5, 4, 3};                      // composite elements per axis
  double spacing_m = 0.012;                               // between element centres, m
  double element_radius_m = 0.006;                        // ≥ spacing/2: a shaft cannot slip in
  double element_mass_kg = 0.0008;
  double stiffness_n_per_m = 50.0;  // radial slide spring (3 N ≈ 4-5 mm of indentation)
  double damping_ns_per_m = 0.5;
  double smooth_timeconst_s = 0.02;  // neighbour coupling (composite solrefsmooth), s
  double fix_timeconst_s = 0.02;     // each slide's pull to rest (joint solreffix), s
  // Instrument–tissue friction; 0: frictionless (condim 1), the default. With friction, the
  // noslip pass the pieces' grasps need makes it stick exactly, and as an element slides only
  // radially, blades pressed into the gap between elements lock there (5-130 N for 2-8 mm).
  double friction = 0.0;
  double force_threshold_n = 3.0;  // the task's "too much force on tissue", N
  double retraction_m = 0.0025;    // the retraction task: largest element displacement to reach, m
  template <class V>
  void visit(V& v) {
    v("enabled", enabled);
    v("bed_center_m", bed_center_m);
    v("bed_radii_m", bed_radii_m);
    v("sac_center_m", sac_center_m);
    v("count", count);
    v("spacing_m", spacing_m);
    v("element_radius_m", element_radius_m);
    v("element_mass_kg", element_mass_kg);
    v("stiffness_n_per_m", stiffness_n_per_m);
    v("damping_ns_per_m", damping_ns_per_m);
    v("smooth_timeconst_s", smooth_timeconst_s);
    v("fix_timeconst_s", fix_timeconst_s);
    v("friction", friction);
    v("force_threshold_n", force_threshold_n);
    v("retraction_m", retraction_m);
  }
};

struct PracticeConfig {
  bool enabled = false;  // the practice scene instead of the bench phantom
  PracticeInstrumentConfig instrument;
  PracticeObjectsConfig objects;
  PracticeTissueConfig tissue;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled);
    v("instrument", instrument);
    v("objects", objects);
    v("tissue", tissue);
  }
};

// Instrument joint commands of one arm (held between writes), rad.
struct InstrumentCommand {
  double wrist_pitch_rad = 0.0;
  double wrist_yaw_rad = 0.0;
  double jaw_rad = 0.0;  // each jaw's opening (both jaws alike); 0 closed, pinching what is between
};

}  // namespace openmaster::sim
