#pragma once
// In-memory view of one recorded session, per hand: what the analysis reads out of an MCAP
// recording (analysis/session_reader) or receives directly from a simulation. Every series is
// stamped in ns; positions in m; W = console world, F = follower base.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

#include "analysis/tracking.hpp"

namespace openmaster::analysis {

// MasterState stream (operator side), 200 Hz.
struct MasterSeries {
  std::vector<int64_t> t_ns;        // MasterState.stamp_ns (sender clock)
  std::vector<int64_t> publish_ns;  // publication time (sender clock), if recorded; else = t_ns
  std::vector<uint32_t> seq;
  std::vector<Eigen::Vector3d> p_W_m;
  std::vector<Eigen::Quaterniond> q_W;
  std::vector<double> grasp;     // 0 … 1
  std::vector<uint8_t> engaged;  // clutch bit
  std::vector<uint8_t> flags;
  [[nodiscard]] std::size_t size() const { return t_ns.size(); }
  void reserve(std::size_t n) {
    t_ns.reserve(n);
    publish_ns.reserve(n);
    seq.reserve(n);
    p_W_m.reserve(n);
    q_W.reserve(n);
    grasp.reserve(n);
    engaged.reserve(n);
    flags.reserve(n);
  }
};

// Target updates (patient side) with the MasterState they came from.
struct TargetSeries {
  std::vector<int64_t> t_ns;             // when the target was computed (follower clock)
  std::vector<int64_t> source_stamp_ns;  // MasterState.stamp_ns it came from
  std::vector<uint32_t> source_seq;
  std::vector<uint8_t> hold;  // 1: target invalid, follower holds
  Trajectory tip_F;           // the target, m, in F (same stamps as t_ns)
  std::vector<double> roll_rad;
  void reserve(std::size_t n) {
    t_ns.reserve(n);
    source_stamp_ns.reserve(n);
    source_seq.reserve(n);
    hold.reserve(n);
    tip_F.reserve(n);
    roll_rad.reserve(n);
  }
};

// What the follower side received: one timing record per MasterState it decoded (after the link
// and any fault stage), in the order it was received.
struct ReceivedSeries {
  std::vector<int64_t> received_ns;   // when it was received (follower clock)
  std::vector<int64_t> published_ns;  // its publication time (sender clock)
  std::vector<uint32_t> seq;          // MasterState.seq
  [[nodiscard]] std::size_t size() const { return received_ns.size(); }
  void reserve(std::size_t n) {
    received_ns.reserve(n);
    published_ns.reserve(n);
    seq.reserve(n);
  }
};

// Follower state (measured).
struct FollowerSeries {
  Trajectory tip_F;              // measured instrument tip in F
  std::vector<double> roll_rad;  // measured instrument roll
  std::vector<double> rcm_deviation_m;
  std::vector<uint8_t> adapter_state;  // link::AdapterState
  std::vector<uint8_t> reason;         // link::HoldReason
  void reserve(std::size_t n) {
    tip_F.reserve(n);
    roll_rad.reserve(n);
    rcm_deviation_m.reserve(n);
    adapter_state.reserve(n);
    reason.reserve(n);
  }
};

// Wrist motors (both axes of one hand), 200 Hz.
struct WristSeries {
  std::vector<int64_t> t_ns;
  std::vector<Eigen::Vector2d> current_a;      // commanded current per axis, A
  std::vector<Eigen::Vector2d> temperature_c;  // case temperature per axis (measured or model), °C
  std::vector<Eigen::Vector2d> copper_loss_w;  // per axis, W
  std::vector<uint8_t> protection;             // 0 normal, 1 derating, 2 cut-off
  void reserve(std::size_t n) {
    t_ns.reserve(n);
    current_a.reserve(n);
    temperature_c.reserve(n);
    copper_loss_w.reserve(n);
    protection.reserve(n);
  }
};

// Raw pedal transitions.
struct PedalSeries {
  std::vector<int64_t> t_ns;
  std::vector<uint8_t> pressed;
};

// Segment labels (e.g. the bench motions "line", "circle", "free"), from the operator model's
// ground truth or from annotations.
struct Segment {
  std::string label;
  int64_t t_begin_ns = 0;
  int64_t t_end_ns = 0;
};

struct HandData {
  std::string side;  // "right" / "left"
  MasterSeries master;
  TargetSeries target;
  ReceivedSeries received;
  FollowerSeries follower;
  WristSeries wrist;
  PedalSeries pedal;
  std::vector<Segment> segments;
  Trajectory truth_hand_W;  // operator-model hand target (simulation ground truth), if any
  [[nodiscard]] bool has_master() const { return master.size() > 1; }
  [[nodiscard]] bool has_follower() const {
    return follower.tip_F.size() > 1 && target.tip_F.size() > 1;
  }
  [[nodiscard]] bool has_received() const { return received.size() > 1; }
  [[nodiscard]] bool has_wrist() const { return wrist.t_ns.size() > 1; }
};

// The practice scene (recorded only when the follower ran it), frame S = the follower scene.
struct InstrumentSeries {  // per arm, 100 Hz
  std::vector<int64_t> t_ns;
  std::vector<double> jaw_command_rad;
  std::vector<double> jaw_rad;  // mean opening of the two jaws
  std::vector<Eigen::Vector3d> grip_S_m;
  std::vector<double> pinch_force_n;
  std::vector<double> tissue_force_n;
  std::vector<int8_t> held_piece;  // −1 none
  std::vector<uint8_t> touches_other;
  [[nodiscard]] std::size_t size() const { return t_ns.size(); }
};
struct PracticeData {
  std::vector<std::string> arms;             // "right", "left": sides with an instrument channel
  std::vector<InstrumentSeries> instrument;  // per arm, same order
  // Pieces (50 Hz): per sample, every piece's centre and in-target flag.
  std::vector<int64_t> objects_t_ns;
  std::vector<std::vector<Eigen::Vector3d>> piece_S_m;  // [sample][piece]
  std::vector<std::vector<uint8_t>> piece_in_target;    // [sample][piece]
  double board_top_m = 0.0, piece_half_size_m = 0.0, target_radius_m = 0.0;
  Eigen::Vector2d target_center_m = Eigen::Vector2d::Zero();
  // Tissue (50 Hz).
  std::vector<int64_t> tissue_t_ns;
  std::vector<double> tissue_max_displacement_m;
  double force_threshold_n = 0.0, retraction_target_m = 0.0;
  [[nodiscard]] bool any() const { return !instrument.empty() || !objects_t_ns.empty(); }
};

struct SessionData {
  std::vector<HandData> hands;
  PracticeData practice;           // empty unless the recording has the practice scene's channels
  std::vector<std::string> notes;  // what was missing or cut (truncated file, absent channels)
  double true_follower_lag_s = -1.0;  // simulation ground truth if known (metadata)
};

}  // namespace openmaster::analysis
