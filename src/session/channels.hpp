#pragma once
// The one mapping of each side onto the recorded channels (record/session_layout.hpp), used by
// `sim`, `console` and `follower` alike, so a channel means the same thing whichever command wrote
// it. Each recorder holds its messages preallocated; record() only copies values and pushes
// through a lock-free lane (never allocates).
//
// Console hand, per 200 Hz cycle (log time = publish time = the cycle's time):
//   master_state      the sample as it leaves (link::MasterState)
//   leader/measured_js q1..q6 the PiPER's feedback (position, velocity, reported effort);
//                     q7, q8 the wrist joint angles, velocities and the wrist law's torque
//   leader/servo_jf   Eq. 1's commanded feed-forward torques τ_m, joints 1..6
//   wrist/state       angles, velocities, commanded and reported currents, model and reported
//                     temperatures, copper loss, duty, protection state, motion gate
//   grasp, clutch     the grasp sample (raw, unwrapped, normalised) and the clutch state
//   operator/truth    the simulated operator's ground truth (simulated consoles only)
// Follower arm:
//   master_state      (follower process only: the console writes it in-process) at publication
//   timing            per sample: sampled, published, received, target-updated (−1: dropped)
//   tool_target       the adapter's target after each sample
//   follower_state    at record_rate_hz; rcm_deviation_m is the platform's measured truth
//   follower/measured_js at 100 Hz: FR3 joint positions, velocities (effort 0: not measured)
// Practice scene (simulated follower, follower_world.practice.enabled), from the platform's truth:
//   follower/instrument  per arm at 100 Hz: wrist and jaw angles, jaw command, shaft end, grip
//                        point, jaw frame, pinch and tissue forces, held piece, instrument contact
//   /openmaster/scene/objects at 50 Hz: piece poses, in-target flags, board and zone geometry
//   /openmaster/scene/tissue  at 50 Hz: the sac's surface elements, largest displacement, bed

#include <array>
#include <cstdint>

#include "follower/follower_arm.hpp"
#include "leader/console_hand.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_msgs.hpp"
#include "session/session_recorder.hpp"
#include "sim/follower_world.hpp"
#include "sim/operator_model.hpp"

namespace openmaster::session {

class ConsoleHandRecord {
 public:
  explicit ConsoleHandRecord(int hand);
  // Every console channel of one cycle (not the truth).
  void record(SessionRecorder& rec, record::RecordLane& lane, const leader::ConsoleHand& hand,
              const link::MasterState& ms, int64_t now_ns) noexcept;
  // operator/truth for this cycle (simulated operator), with the segment label.
  void record_truth(SessionRecorder& rec, record::RecordLane& lane, const sim::OperatorTruth& truth,
                    const std::string& segment, uint32_t seq, int64_t now_ns) noexcept;

 private:
  int hand_;
  record::ros::JointState js_;  // q1..q8
  record::ros::JointState jf_;  // joint1..6
};

// What the follower side knows of one received sample.
struct SampleTiming {
  int64_t sampled_ns = 0;    // sampling time on the follower's clock
  int64_t published_ns = 0;  // publication time on the follower's clock
  int64_t received_ns = 0;   // arrival
  int64_t applied_ns = 0;    // the tick that handed it to the adapter
};

class FollowerArmRecord {
 public:
  FollowerArmRecord(int hand, double record_rate_hz);
  // master_state (when record_master), timing and tool_target of one sample.
  void record_sample(SessionRecorder& rec, record::RecordLane& lane,
                     const follower::FollowerArm& arm, const link::MasterState& ms,
                     const SampleTiming& t, bool dropped, bool record_master) noexcept;
  // follower_state and follower/measured_js at their rates (cycle = the 1 kHz cycle count);
  // rcm_deviation_m from the platform's truth, read only when follower_state is due (reading it
  // brings the platform's kinematics up to date).
  void record_cycle(SessionRecorder& rec, record::RecordLane& lane,
                    const follower::FollowerArm& arm, const sim::FollowerWorld& world,
                    int64_t cycle, int64_t now_ns) noexcept;

 private:
  int hand_;
  int64_t record_every_;
  int64_t last_master_log_ns_ = 0;
  record::ros::JointState js_;  // fr3_joint1..7
};

// The practice scene's channels (above), written on the follower's lane after each cycle's arms.
// The constructor takes the static geometry from the world and checks that the scene fits the
// messages (throws std::invalid_argument naming the config key otherwise).
class PracticeRecord {
 public:
  explicit PracticeRecord(const sim::FollowerWorld& world);
  void record_cycle(SessionRecorder& rec, record::RecordLane& lane, const sim::FollowerWorld& world,
                    int64_t cycle, int64_t now_ns) noexcept;

 private:
  std::array<record::InstrumentStateMsg, 2> instrument_{};
  record::PracticeObjectsMsg objects_;
  record::TissueStateMsg tissue_;
};

}  // namespace openmaster::session
