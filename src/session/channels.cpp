#include "session/channels.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace openmaster::session {

namespace {

record::ros::JointState make_joint_state(const char* prefix, int n, const char* frame) {
  record::ros::JointState js;
  for (int i = 0; i < n; ++i) js.name.push_back(fmt::format("{}{}", prefix, i + 1));
  js.position.assign(static_cast<std::size_t>(n), 0.0);
  js.velocity.assign(static_cast<std::size_t>(n), 0.0);
  js.effort.assign(static_cast<std::size_t>(n), 0.0);
  js.header.frame_id = frame;
  return js;
}

}  // namespace

ConsoleHandRecord::ConsoleHandRecord(int hand)
    : hand_(hand),
      js_(make_joint_state("q", 8, hand == 0 ? "right_base" : "left_base")),
      jf_(make_joint_state("joint", 6, hand == 0 ? "right_base" : "left_base")) {}

void ConsoleHandRecord::record(SessionRecorder& rec, record::RecordLane& lane,
                               const leader::ConsoleHand& hand, const link::MasterState& ms,
                               int64_t now) noexcept {
  const HandChannels& ch = rec.channels(hand_);
  rec.push(lane, ch.master, ms.seq, now, now, ms);
  // Leader joints: measured.
  js_.header.stamp = record::ros::Time::from_ns(now);
  const auto& fb = hand.arm_feedback();
  for (std::size_t j = 0; j < 6; ++j) {
    js_.position[j] = fb.q_rad[j];
    js_.velocity[j] = fb.qd_rad_s[j];
    js_.effort[j] = fb.effort_nm[j];
  }
  for (std::size_t k = 0; k < 2; ++k) {
    const int axis = static_cast<int>(k);
    js_.position[6 + k] = hand.wrist_joint_rad()[k];
    js_.velocity[6 + k] = hand.wrist_feedback(axis).velocity_rad_s;
    js_.effort[6 + k] = hand.wrist_status(axis).torque_nm;
  }
  rec.push(lane, ch.leader_js, ms.seq, now, now, js_);
  // Eq. 1's command.
  jf_.header.stamp = js_.header.stamp;
  for (std::size_t j = 0; j < 6; ++j) jf_.effort[j] = hand.arm_command().tau_ff_nm[j];
  rec.push(lane, ch.leader_jf, ms.seq, now, now, jf_);
  // Wrist.
  record::WristStateMsg w;
  w.stamp_ns = now;
  w.side = static_cast<uint8_t>(hand_);
  w.mode = hand.config().wrist.mode == leader::WristMode::kCurrentOn ? 1 : 0;
  for (std::size_t i = 0; i < 2; ++i) {
    const int axis = static_cast<int>(i);
    const leader::WristAxisStatus& st = hand.wrist_status(axis);
    const devices::WristFeedback& wf = hand.wrist_feedback(axis);
    w.angle_rad[i] = hand.wrist_joint_rad()[i];
    w.velocity_rad_s[i] = wf.velocity_rad_s;
    w.current_command_a[i] = st.command_a;
    w.current_reported_a[i] = wf.current_a;
    w.temperature_model_c[i] = st.thermal.estimate_c;
    w.temperature_reported_c[i] = wf.temperature_c;
    w.copper_loss_w[i] = st.thermal.copper_loss_w;
    w.duty[i] = st.thermal.duty;
    w.protection = std::max(w.protection, static_cast<uint8_t>(st.thermal.state));
    w.motion_detected = w.motion_detected || st.gate > 0.5;
  }
  rec.push(lane, ch.wrist, ms.seq, now, now, w);
  // Grasp and clutch.
  record::GraspStateMsg g;
  g.stamp_ns = hand.grasp_sample().stamp_ns;
  g.side = static_cast<uint8_t>(hand_);
  g.ok = hand.grasp_status().ok;
  g.raw_deg = hand.grasp_sample().angle_deg;
  g.unwrapped_deg = hand.grasp_status().angle_deg;
  g.grasp = hand.grasp_status().grasp;
  rec.push(lane, ch.grasp, ms.seq, now, now, g);
  record::ClutchStateMsg c;
  c.stamp_ns = now;
  c.side = static_cast<uint8_t>(hand_);
  c.pedal_pressed = hand.clutch_status().raw_pressed;
  c.engaged = hand.clutch_status().engaged;
  rec.push(lane, ch.clutch, ms.seq, now, now, c);
}

void ConsoleHandRecord::record_truth(SessionRecorder& rec, record::RecordLane& lane,
                                     const sim::OperatorTruth& truth, const std::string& segment,
                                     uint32_t seq, int64_t now) noexcept {
  record::OperatorTruthMsg t;
  t.stamp_ns = now;
  t.side = static_cast<uint8_t>(hand_);
  t.holding = truth.holding;
  t.wants_engaged = truth.engaged_intent;
  const Eigen::Quaterniond q(truth.X_WH.linear());
  for (int i = 0; i < 3; ++i) {
    t.hand_position_m[static_cast<std::size_t>(i)] = truth.X_WH.translation()[i];
  }
  t.hand_orientation_xyzw = {q.x(), q.y(), q.z(), q.w()};
  t.grasp_target = truth.lever_deg;
  t.set_segment(segment);
  rec.push(lane, rec.channels(hand_).truth, seq, now, now, t);
}

FollowerArmRecord::FollowerArmRecord(int hand, double record_rate_hz)
    : hand_(hand),
      record_every_(std::max<int64_t>(1, std::llround(1000.0 / std::max(1.0, record_rate_hz)))),
      js_(make_joint_state("fr3_joint", 7, hand == 0 ? "right_fr3_base" : "left_fr3_base")) {}

void FollowerArmRecord::record_sample(SessionRecorder& rec, record::RecordLane& lane,
                                      const follower::FollowerArm& arm, const link::MasterState& ms,
                                      const SampleTiming& t, bool dropped,
                                      bool record_master) noexcept {
  const HandChannels& ch = rec.channels(hand_);
  if (record_master) {
    // Logged at its publication time (monotonic per hand), not at arrival: a burst of samples
    // after a stall on the console side keeps its true timing.
    const int64_t pub_ns = std::max(t.published_ns, last_master_log_ns_ + 1);
    last_master_log_ns_ = pub_ns;
    rec.push(lane, ch.master, ms.seq, pub_ns, pub_ns, ms);
  }
  record::TimingMsg timing;
  timing.seq = ms.seq;
  timing.side = static_cast<uint8_t>(hand_);
  timing.sampled_ns = t.sampled_ns;
  timing.published_ns = t.published_ns;
  timing.received_ns = t.received_ns;
  timing.target_updated_ns = dropped ? -1 : t.applied_ns;
  rec.push(lane, ch.timing, ms.seq, t.applied_ns, t.published_ns, timing);
  rec.push(lane, ch.tool_target, ms.seq, t.applied_ns, t.applied_ns, arm.adapter().target());
}

void FollowerArmRecord::record_cycle(SessionRecorder& rec, record::RecordLane& lane,
                                     const follower::FollowerArm& arm,
                                     const sim::FollowerWorld& world, int64_t cycle,
                                     int64_t now) noexcept {
  const HandChannels& ch = rec.channels(hand_);
  if (cycle % record_every_ == 0) {
    link::FollowerState fs = arm.state();
    fs.rcm_deviation_m = world.rcm_deviation_m(hand_);  // the platform's truth
    rec.push(lane, ch.follower_state, fs.seq, now, now, fs);
  }
  if (cycle % 10 == 0) {
    js_.header.stamp = record::ros::Time::from_ns(now);
    const auto& fb = arm.feedback();
    for (std::size_t j = 0; j < 7; ++j) {
      js_.position[j] = fb.q_rad[static_cast<int>(j)];
      js_.velocity[j] = fb.qd_rad_s[static_cast<int>(j)];
      js_.effort[j] = 0.0;
    }
    rec.push(lane, ch.follower_js, static_cast<uint32_t>(cycle), now, now, js_);
  }
}

namespace {
// (A fixed-size vector by value: an Eigen::Ref<VectorXd> parameter would copy an expression
// into a heap temporary on the 1-kHz path.)
void copy_to(std::array<double, 3>& out, const core::Vec3& v) {
  for (std::size_t i = 0; i < 3; ++i) out[i] = v[static_cast<Eigen::Index>(i)];
}
}  // namespace

PracticeRecord::PracticeRecord(const sim::FollowerWorld& world) {
  const sim::PracticeConfig& pc = world.config().practice;
  const int pieces = world.piece_count();
  const int elements = world.tissue().elements;
  if (pieces < 0 || static_cast<std::size_t>(pieces) > record::PracticeObjectsMsg::kMaxPieces) {
    throw std::invalid_argument(fmt::format(
        "follower_world.practice.objects.count: {} pieces, the recording holds at most {}", pieces,
        record::PracticeObjectsMsg::kMaxPieces));
  }
  if (static_cast<std::size_t>(elements) > record::TissueStateMsg::kMaxElements) {
    throw std::invalid_argument(fmt::format(
        "follower_world.practice.tissue.count: {} surface elements, the recording holds at most {}",
        elements, record::TissueStateMsg::kMaxElements));
  }
  for (std::size_t a = 0; a < 2; ++a) instrument_[a].side = static_cast<uint8_t>(a);
  const auto& o = pc.objects;
  objects_.board_center_m = o.board_center_m;
  objects_.board_half_size_m = o.board_half_size_m;
  objects_.target_center_m = o.target_center_m;
  objects_.target_radius_m = o.target_radius_m;
  objects_.piece_half_size_m = o.half_size_m;
  objects_.pieces = static_cast<uint32_t>(pieces);
  const auto& t = pc.tissue;
  tissue_.bed_center_m = t.bed_center_m;
  tissue_.bed_radii_m = t.bed_radii_m;
  tissue_.element_radius_m = t.element_radius_m;
  tissue_.force_threshold_n = t.force_threshold_n;
  tissue_.retraction_target_m = t.retraction_m;
  tissue_.elements = static_cast<uint32_t>(elements);
}

void PracticeRecord::record_cycle(SessionRecorder& rec, record::RecordLane& lane,
                                  const sim::FollowerWorld& world, int64_t cycle,
                                  int64_t now) noexcept {
  if (cycle % 10 == 0) {
    for (int a = 0; a < 2; ++a) {
      record::InstrumentStateMsg& m = instrument_[static_cast<std::size_t>(a)];
      const sim::InstrumentTruth it = world.instrument_truth(a);
      const sim::Pose X_SF = world.X_SF(a);
      m.stamp_ns = now;
      m.held_piece = static_cast<int8_t>(it.held_piece);
      m.touches_other_instrument = it.touches_other_instrument;
      m.wrist_pitch_rad = it.wrist_pitch_rad;
      m.wrist_yaw_rad = it.wrist_yaw_rad;
      m.jaw_a_rad = it.jaw_a_rad;
      m.jaw_b_rad = it.jaw_b_rad;
      m.jaw_command_rad = it.jaw_command_rad;
      const sim::FollowerTruth ft = world.truth(a);
      copy_to(m.shaft_end_m, X_SF * ft.p_FI);
      copy_to(m.shaft_axis, X_SF.linear() * ft.shaft_axis_F);
      copy_to(m.base_position_m, X_SF.translation());
      m.base_yaw_rad = std::atan2(X_SF.linear()(1, 0), X_SF.linear()(0, 0));
      copy_to(m.grip_position_m, X_SF * it.grip_F);
      const core::Vec3 z = (X_SF.linear() * it.jaw_axis_F).normalized();
      const core::Vec3 x = (X_SF.linear() * it.jaw_open_F).normalized();
      Eigen::Matrix3d R;
      R.col(0) = x;
      R.col(1) = z.cross(x);
      R.col(2) = z;
      const Eigen::Quaterniond q(R);
      m.jaw_orientation_xyzw = {q.x(), q.y(), q.z(), q.w()};
      m.pinch_force_n = it.pinch_force_n;
      m.tissue_force_n = it.tissue_force_n;
      rec.push(lane, rec.channels(a).instrument, static_cast<uint32_t>(cycle), now, now, m);
    }
  }
  if (cycle % 20 == 0) {
    objects_.stamp_ns = now;
    for (std::size_t k = 0; k < objects_.pieces; ++k) {
      const sim::PieceTruth p = world.piece(static_cast<int>(k));
      copy_to(objects_.piece_position_m[k], p.p_S);
      objects_.piece_orientation_xyzw[k] = {p.q_S.x(), p.q_S.y(), p.q_S.z(), p.q_S.w()};
      objects_.piece_in_target[k] = p.in_target;
    }
    rec.push(lane, rec.scene_objects(), static_cast<uint32_t>(cycle), now, now, objects_);
    tissue_.stamp_ns = now;
    tissue_.max_displacement_m = world.tissue().max_displacement_m;
    for (std::size_t i = 0; i < tissue_.elements; ++i) {
      const core::Vec3 e = world.tissue_element_S(static_cast<int>(i));
      for (std::size_t j = 0; j < 3; ++j) {
        tissue_.element_position_m[3 * i + j] = static_cast<float>(e[static_cast<Eigen::Index>(j)]);
      }
    }
    rec.push(lane, rec.scene_tissue(), static_cast<uint32_t>(cycle), now, now, tissue_);
  }
}

}  // namespace openmaster::session
