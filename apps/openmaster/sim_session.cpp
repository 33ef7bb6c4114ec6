#include "openmaster/sim_session.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <memory>

#include "core/clock.hpp"
#include "core/units.hpp"
#include "follower/follower_arm.hpp"
#include "leader/console_hand.hpp"
#include "link/codec.hpp"
#include "link/fault_stage.hpp"
#include "link/inproc.hpp"
#include "openmaster/live_ui.hpp"
#include "openmaster/session_recorder.hpp"
#include "record/ros_msgs.hpp"
#include "record/session_msgs.hpp"
#include "sim/follower_platform.hpp"
#include "sim/leader_oracle.hpp"
#include "sim/scheduler.hpp"

namespace openmaster::app {

namespace {

constexpr int64_t kConsolePeriodNs = 5'000'000;   // 200 Hz
constexpr int64_t kFollowerPeriodNs = 1'000'000;  // 1 kHz

record::ros::JointState make_joint_state(const char* prefix, int n) {
  record::ros::JointState js;
  for (int i = 0; i < n; ++i) js.name.push_back(fmt::format("{}{}", prefix, i + 1));
  js.position.assign(static_cast<std::size_t>(n), 0.0);
  js.velocity.assign(static_cast<std::size_t>(n), 0.0);
  js.effort.assign(static_cast<std::size_t>(n), 0.0);
  return js;
}

}  // namespace

const char* scenario_name(Scenario s) {
  switch (s) {
    case Scenario::kBench:
      return "bench";
    case Scenario::kClutch:
      return "clutch";
    case Scenario::kProcedure:
      return "procedure";
    case Scenario::kHandsOn:
      return "hands-on";
  }
  return "?";
}

std::vector<OperatorSegment> plan_operator_segments(Scenario scenario, double duration_s,
                                                    uint64_t seed, const sim::OperatorConfig& base,
                                                    double bench_segment_s) {
  std::vector<OperatorSegment> plan;
  auto make = [&](const char* label, sim::OperatorScript script, double length_s) {
    OperatorSegment p;
    p.label = label;
    p.config = base;
    p.config.seed = seed * 1000 + plan.size();
    p.config.script = script;
    p.config.duration_s = length_s;
    if (!plan.empty()) p.config.pedal_press_at_s = 0.0;  // stays engaged across the boundary
    plan.push_back(p);
  };
  switch (scenario) {
    case Scenario::kBench: {
      const double seg = duration_s > 0 ? duration_s / 4.0 : bench_segment_s;
      make("line", sim::OperatorScript::kLine, seg);
      make("circle", sim::OperatorScript::kCircle, seg);
      make("free", sim::OperatorScript::kFree, seg);
      make("clutch", sim::OperatorScript::kClutchTrials, seg);
      break;
    }
    case Scenario::kClutch:
      make("clutch", sim::OperatorScript::kClutchTrials, duration_s > 0 ? duration_s : 40.0);
      break;
    case Scenario::kProcedure:
      make("procedure", sim::OperatorScript::kProcedure, duration_s > 0 ? duration_s : 600.0);
      break;
    case Scenario::kHandsOn:
      make("hands-on", sim::OperatorScript::kHold, duration_s > 0 ? duration_s : 3600.0);
      plan.back().config.pedal_press_at_s = 1e9;  // pedals up: the page presses them
      plan.back().config.hold_twist_interval_s = 0.0;
      plan.back().config.bench_grip_period_s = 0.0;
      break;
  }
  return plan;
}

SimSessionResult run_sim_session(const SimSessionOptions& o) {
  SimSessionConfig cfg = o.config;
  cfg.console.world.truth.seed = o.seed;
  const bool realtime = o.realtime || o.live != nullptr;
  if (realtime) cfg.console.scheduler.pacing = sim::Pacing::kWallClock;
  if (o.follower_tau_s == 0.0) {
    cfg.follower.rcm.response = follower::Response::kFast;
  } else if (o.follower_tau_s > 0.0) {
    cfg.follower.rcm.response = follower::Response::kLag;
    cfg.follower.rcm.tau_s = o.follower_tau_s;
  }

  // --- Console side: simulated rig + devices, real controllers. ---
  core::SimClock clock;
  sim::SimConsole console(cfg.console, clock, o.source_dir);
  sim::LockstepScheduler scheduler(clock, cfg.console.scheduler);
  std::array<leader::LeaderConfig, 2> leader_cfg{cfg.right, cfg.left};
  for (int a = 0; a < 2; ++a) {
    auto& lc = leader_cfg[static_cast<std::size_t>(a)];
    const auto& placement = cfg.console.world.arms[static_cast<std::size_t>(a)];
    lc.placement.base_xyz_m = placement.base_xyz_m;
    lc.placement.base_rpy_rad = placement.base_rpy_rad;
    lc.model = cfg.console.world.chain;  // the controller's model is the rig's nominal model
    if (cfg.calibration == Calibration::kOracle) {
      const sim::ArmCalibration cal =
          sim::oracle_arm_calibration(console.world(), a, placement.q0_rad);
      lc.arm.gravity_scale = cal.gravity_scale;
      lc.arm.bias_torque_nm = cal.bias_torque_nm;
      // Grasp: the rig's AS5600 reads zero_deg at lever open and turns sign·gear per lever degree.
      const sim::SimGraspConfig& g = cfg.console.grasp;
      lc.grasp.sign = g.sign;
      lc.grasp.open_deg = g.sign * g.zero_deg[static_cast<std::size_t>(a)];
      lc.grasp.closed_deg = lc.grasp.open_deg + g.gear_ratio * cfg.operator_model.lever_travel_deg;
    }
  }
  sim::ConsoleDevices dev = console.devices();
  std::vector<std::unique_ptr<leader::ConsoleHand>> hands;
  for (std::size_t a = 0; a < 2; ++a) {
    hands.push_back(std::make_unique<leader::ConsoleHand>(
        leader_cfg[a], o.source_dir,
        leader::ConsoleHandDevices{
            dev.arm[a], {dev.wrist[a][0], dev.wrist[a][1]}, dev.grasp[a], dev.pedal[a]}));
  }

  // --- Follower side: simulated dual-FR3 platform, adapters + RCM controllers. ---
  sim::FollowerWorld world(cfg.follower_world);
  const follower::FollowerConfig fcfg = sim::follower_config_for(cfg.follower, world);
  follower::validate(fcfg, "follower config (derived from the simulated platform)");
  std::vector<std::unique_ptr<follower::FollowerArm>> arms;
  arms.push_back(std::make_unique<follower::FollowerArm>(link::Side::kRight, fcfg, world.robot(0)));
  arms.push_back(std::make_unique<follower::FollowerArm>(link::Side::kLeft, fcfg, world.robot(1)));

  // --- The link: MasterState bytes only. ---
  const auto latency_ns = core::s_to_ns(cfg.link_latency_s);
  std::array<link::InprocChannel, 2> channel{link::InprocChannel(latency_ns),
                                             link::InprocChannel(latency_ns)};
  // Optional fault stage per hand, on the follower side of the channel: what the channel
  // delivers passes through the stage, whose output goes to decode and the adapter.
  cfg.link_fault.validate();
  std::array<std::unique_ptr<link::FaultStage>, 2> fault_stage;
  if (cfg.link_fault.any()) {
    for (std::size_t a = 0; a < 2; ++a) {
      link::FaultConfig fc = cfg.link_fault;
      fc.seed = cfg.link_fault.seed * 0x9E3779B97F4A7C15ULL + o.seed * 1000003ULL + a;
      fault_stage[a] = std::make_unique<link::FaultStage>(fc);
    }
  }

  // --- Recording. ---
  std::filesystem::create_directories(o.out_dir);
  const double lag_s = fcfg.rcm.effective_tau_s() + fcfg.rcm.effective_dead_time_s();
  SessionRecorder rec(
      o.out_dir / "session.mcap", o.source_dir,
      {{"scenario", scenario_name(o.scenario)},
       {"seed", std::to_string(o.seed)},
       {"follower_tau_s", fmt::format("{}", fcfg.rcm.effective_tau_s())},
       {"follower_dead_time_s", fmt::format("{}", fcfg.rcm.effective_dead_time_s())},
       {"follower_lag_s", fmt::format("{}", lag_s)},
       {"link_latency_s", fmt::format("{}", cfg.link_latency_s)},
       {"devices", "sim"},
       {"transport", "inproc"},
       {"link_fault", link::to_fault_spec(cfg.link_fault)}},
      /*lossless=*/!realtime);
  if (o.live != nullptr) {
    rec.attach_live(o.live->server());
    o.live->start();  // before the wall-clock reference of the deadline check is taken
  }
  record::RecordLane& console_lane = rec.lane(0);
  record::RecordLane& follower_lane = rec.lane(1);

  // --- Operator segments. ---
  const std::vector<OperatorSegment> plan = plan_operator_segments(
      o.scenario, o.duration_s, o.seed, cfg.operator_model, cfg.bench_segment_s);
  std::vector<std::unique_ptr<sim::OperatorModel>> ops;
  std::vector<int64_t> segment_start_ns;
  int64_t total_ns = 0;
  for (const auto& p : plan) {
    ops.push_back(std::make_unique<sim::OperatorModel>(console.world(), p.config));
    segment_start_ns.push_back(total_ns);
    total_ns += core::s_to_ns(p.config.duration_s);
  }
  std::size_t current = 0;
  scheduler.add_node("operator", 0, [&](int64_t now) {
    while (current + 1 < ops.size() && now >= segment_start_ns[current + 1]) {
      ++current;
      ops[current]->start(now);
    }
    ops[current]->update(now);
  });
  console.attach(scheduler);
  console.activate_all();
  for (auto& h : hands) h->activate();
  ops[0]->start(clock.now_ns());

  // Preallocated recording messages.
  std::array<record::ros::JointState, 2> leader_js{make_joint_state("q", 8),
                                                   make_joint_state("q", 8)};
  std::array<record::ros::JointState, 2> leader_jf{make_joint_state("joint", 6),
                                                   make_joint_state("joint", 6)};
  std::array<record::ros::JointState, 2> follower_js{make_joint_state("fr3_joint", 7),
                                                     make_joint_state("fr3_joint", 7)};
  for (std::size_t a = 0; a < 2; ++a) {
    leader_js[a].header.frame_id = a == 0 ? "right_base" : "left_base";
    leader_jf[a].header.frame_id = leader_js[a].header.frame_id;
    follower_js[a].header.frame_id = a == 0 ? "right_fr3_base" : "left_fr3_base";
  }
  std::array<std::array<uint8_t, link::kMasterStateWireSize>, 2> wire{};
  int64_t missed = 0;
  std::array<int64_t, 2> last_cycle_ns{-1, -1};  // console, follower
  std::array<int64_t, 2> missed_loop{0, 0}, overruns_loop{0, 0}, max_late_ns{0, 0};
  std::array<bool, 2> was_late{false, false};
  core::SteadyClock wall;
  const int64_t wall_start = wall.now_ns();
  const int64_t sim_start = clock.now_ns();
  int64_t pace_wall0_ns = -1, pace_sim0_ns = 0;

  auto check_slot = [&](int which, int64_t now, int64_t period) {
    const auto w = static_cast<std::size_t>(which);
    int64_t& last = last_cycle_ns[w];
    if (last >= 0 && now - last != period) {
      ++missed;
      ++missed_loop[w];
    }
    last = now;
    if (realtime) {
      // Reference: the first cycle after the first paced tick (the scheduler's pacing starts
      // at the end of tick 0, so set-up and the first tick's work are not lateness).
      const int64_t wall_now = wall.now_ns();
      if (pace_wall0_ns < 0) {
        if (now == sim_start) return;
        pace_wall0_ns = wall_now;
        pace_sim0_ns = now;
      }
      const double rtf = cfg.console.scheduler.real_time_factor;
      const auto sim_elapsed = static_cast<double>(now - pace_sim0_ns) / rtf;
      const double late_ns = static_cast<double>(wall_now - pace_wall0_ns) - sim_elapsed;
      max_late_ns[w] = std::max(max_late_ns[w], static_cast<int64_t>(late_ns));
      if (late_ns > static_cast<double>(period)) {
        ++missed;  // the wall clock is more than one period ahead: this cycle is late
        ++missed_loop[w];
        if (!was_late[w]) ++overruns_loop[w];  // a new episode of lateness
        was_late[w] = true;
      } else {
        was_late[w] = false;
      }
    }
  };

  // Live page commands (--ui), applied at the console rate. Hands-on input goes through the
  // simulated operator: the drag displaces the hand target (rate-limited, as a hand moves), so
  // the handle is moved by forces and the controllers see what they see with a person.
  struct HandsOn {
    core::Vec3 commanded_W_m = core::Vec3::Zero();  // accumulated page displacement, W, m
    sim::HandsOnInput input;
    double twist = 0.0;         // −1 … 1, roll rate command
    int64_t last_hand_ns = -1;  // last hands-on message, session clock
  };
  constexpr double kHandsOnSpeed_m_s = 0.10;       // hand target speed limit
  constexpr double kHandsOnReach_m = 0.15;         // largest displacement from the start pose
  constexpr double kTwistRate_rad_s = 1.0;         // roll rate at |twist| = 1
  constexpr double kTwistMax_rad = 1.5;            // largest extra roll
  constexpr int64_t kHandTimeoutNs = 500'000'000;  // twist stops without messages
  std::array<HandsOn, 2> hands_on{};
  SimSessionResult r;
  auto apply_live = [&](int64_t now) {
    record::LiveCommand cmd;
    while (o.live != nullptr && o.live->poll(cmd)) {
      for (std::size_t a = 0; a < 2; ++a) {
        if (!record::for_hand(cmd.side, a)) continue;
        HandsOn& h = hands_on[a];
        LiveHandStats& st = r.live[a];
        follower::EndpointAdapter& adapter = arms[a]->adapter();
        apply_adapter_command(cmd, adapter, now, st);  // engage, disable, estop, scale
        // And the simulated operator's pedal and handle, which the page drives here.
        switch (cmd.kind) {
          case record::LiveCommandKind::kEngage:
            h.input.pedal = 1;
            break;
          case record::LiveCommandKind::kRelease:
            ++st.release;
            h.input.pedal = 0;
            break;
          case record::LiveCommandKind::kDisable:
            h.input.pedal = 0;
            break;
          case record::LiveCommandKind::kEstop:
          case record::LiveCommandKind::kScale:
            break;
          case record::LiveCommandKind::kHand: {
            ++st.hand;
            h.commanded_W_m += core::Vec3(cmd.dx_m, cmd.dy_m, cmd.dz_m);
            const double n = h.commanded_W_m.norm();
            if (n > kHandsOnReach_m) h.commanded_W_m *= kHandsOnReach_m / n;
            h.twist = cmd.twist;
            h.input.lever_deg = cmd.grasp * cfg.operator_model.lever_travel_deg;
            h.input.pedal = cmd.clutch ? 1 : 0;
            if (cmd.clutch && adapter.state() == link::AdapterState::kDisabled) adapter.enable(now);
            h.last_hand_ns = now;
            break;
          }
        }
      }
    }
    const double dt = core::ns_to_s(kConsolePeriodNs);
    for (std::size_t a = 0; a < 2 && o.live != nullptr; ++a) {
      HandsOn& h = hands_on[a];
      const core::Vec3 d = h.commanded_W_m - h.input.offset_W_m;
      const double step = kHandsOnSpeed_m_s * dt;
      h.input.offset_W_m += d.norm() > step ? core::Vec3(d * (step / d.norm())) : d;
      if (h.last_hand_ns >= 0 && now - h.last_hand_ns > kHandTimeoutNs) h.twist = 0.0;
      h.input.roll_rad = std::clamp(h.input.roll_rad + h.twist * kTwistRate_rad_s * dt,
                                    -kTwistMax_rad, kTwistMax_rad);
      ops[current]->set_hands_on(static_cast<int>(a), h.input);
    }
  };

  // Console: 200 Hz, both hands.
  scheduler.add_node("console", kConsolePeriodNs, [&](int64_t now) {
    check_slot(0, now, kConsolePeriodNs);
    apply_live(now);
    for (std::size_t a = 0; a < 2; ++a) {
      leader::ConsoleHand& hand = *hands[a];
      const leader::MasterSample& sample = hand.cycle(now);
      link::MasterState ms;
      leader::to_master_state(sample, ms);
      link::encode(ms, wire[a]);
      (void)channel[a].publish(wire[a], now);
      const HandChannels& ch = rec.channels(static_cast<int>(a));
      rec.push(console_lane, ch.master, ms.seq, now, now, ms);
      // The publication time is the MCAP publish_time of master_state; the follower side writes
      // the timing record (one writer per channel keeps the recording deterministic).
      // Leader joints and commands.
      auto& js = leader_js[a];
      js.header.stamp = record::ros::Time::from_ns(now);
      const auto& fb = hand.arm_feedback();
      for (std::size_t j = 0; j < 6; ++j) {
        js.position[j] = fb.q_rad[j];
        js.velocity[j] = fb.qd_rad_s[j];
        js.effort[j] = fb.effort_nm[j];
      }
      for (int k = 0; k < 2; ++k) {
        js.position[6 + static_cast<std::size_t>(k)] =
            hand.wrist_joint_rad()[static_cast<std::size_t>(k)];
        js.velocity[6 + static_cast<std::size_t>(k)] = hand.wrist_feedback(k).velocity_rad_s;
        js.effort[6 + static_cast<std::size_t>(k)] = hand.wrist_status(k).torque_nm;
      }
      rec.push(console_lane, ch.leader_js, ms.seq, now, now, js);
      auto& jf = leader_jf[a];
      jf.header.stamp = js.header.stamp;
      for (std::size_t j = 0; j < 6; ++j) jf.effort[j] = hand.arm_command().tau_ff_nm[j];
      rec.push(console_lane, ch.leader_jf, ms.seq, now, now, jf);
      // Wrist.
      record::WristStateMsg w;
      w.stamp_ns = now;
      w.side = static_cast<uint8_t>(a);
      w.mode = hand.config().wrist.mode == leader::WristMode::kCurrentOn ? 1 : 0;
      for (int k = 0; k < 2; ++k) {
        const auto i = static_cast<std::size_t>(k);
        const leader::WristAxisStatus& st = hand.wrist_status(k);
        const devices::WristFeedback& wf = hand.wrist_feedback(k);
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
      rec.push(console_lane, ch.wrist, ms.seq, now, now, w);
      // Grasp and clutch.
      record::GraspStateMsg g;
      g.stamp_ns = hand.grasp_sample().stamp_ns;
      g.side = static_cast<uint8_t>(a);
      g.ok = hand.grasp_status().ok;
      g.raw_deg = hand.grasp_sample().angle_deg;
      g.unwrapped_deg = hand.grasp_status().angle_deg;
      g.grasp = hand.grasp_status().grasp;
      rec.push(console_lane, ch.grasp, ms.seq, now, now, g);
      record::ClutchStateMsg c;
      c.stamp_ns = now;
      c.side = static_cast<uint8_t>(a);
      c.pedal_pressed = hand.clutch_status().raw_pressed;
      c.engaged = hand.clutch_status().engaged;
      rec.push(console_lane, ch.clutch, ms.seq, now, now, c);
      // Operator ground truth.
      const sim::OperatorTruth& truth = ops[current]->truth(static_cast<int>(a));
      record::OperatorTruthMsg t;
      t.stamp_ns = now;
      t.side = static_cast<uint8_t>(a);
      t.holding = truth.holding;
      t.wants_engaged = truth.engaged_intent;
      const Eigen::Quaterniond q(truth.X_WH.linear());
      for (int i = 0; i < 3; ++i)
        t.hand_position_m[static_cast<std::size_t>(i)] = truth.X_WH.translation()[i];
      t.hand_orientation_xyzw = {q.x(), q.y(), q.z(), q.w()};
      t.grasp_target = truth.lever_deg;
      t.set_segment(plan[current].label);
      rec.push(console_lane, ch.truth, ms.seq, now, now, t);
    }
  });

  // Follower: 1 kHz, both arms; the platform steps after the commands are written.
  int64_t follower_cycles = 0;
  const auto record_every =
      std::max<int64_t>(1, std::llround(1000.0 / std::max(1.0, cfg.follower_record_rate_hz)));
  for (auto& arm : arms) (void)arm->start(clock.now_ns());
  scheduler.add_node("follower", kFollowerPeriodNs, [&](int64_t now) {
    check_slot(1, now, kFollowerPeriodNs);
    for (std::size_t a = 0; a < 2; ++a) {
      follower::FollowerArm& arm = *arms[a];
      const HandChannels& ch = rec.channels(static_cast<int>(a));
      auto on_bytes = [&](std::span<const uint8_t> bytes, int64_t publish_ns) {
        link::MasterState ms;
        const link::DecodeStatus st = link::decode(bytes, ms);
        if (!st.ok()) {
          (void)arm.on_decode_error(now);
          return;
        }
        const follower::AdapterEvent ev = arm.on_master_state(ms, now);
        record::TimingMsg timing;
        timing.seq = ms.seq;
        timing.side = static_cast<uint8_t>(a);
        timing.sampled_ns = ms.stamp_ns;
        timing.published_ns = publish_ns;
        timing.received_ns = now;
        timing.target_updated_ns = ev == follower::AdapterEvent::kDropped ? -1 : now;
        rec.push(follower_lane, ch.timing, ms.seq, now, publish_ns, timing);
        rec.push(follower_lane, ch.tool_target, ms.seq, now, now, arm.adapter().target());
      };
      if (fault_stage[a]) {
        link::FaultStage& stage = *fault_stage[a];
        channel[a].deliver(now, [&](std::span<const uint8_t> bytes, int64_t publish_ns) {
          (void)stage.push(bytes, publish_ns);
        });
        stage.pop(now, on_bytes);
      } else {
        channel[a].deliver(now, on_bytes);
      }
      (void)arm.step(now);
      if (follower_cycles % record_every == 0) {
        link::FollowerState fs = arm.state();
        fs.rcm_deviation_m = world.rcm_deviation_m(static_cast<int>(a));  // the platform's truth
        rec.push(follower_lane, ch.follower_state, fs.seq, now, now, fs);
      }
      if (follower_cycles % 10 == 0) {
        auto& js = follower_js[a];
        js.header.stamp = record::ros::Time::from_ns(now);
        const auto& fb = arm.feedback();
        for (std::size_t j = 0; j < 7; ++j) {
          js.position[j] = fb.q_rad[static_cast<int>(j)];
          js.velocity[j] = fb.qd_rad_s[static_cast<int>(j)];
          js.effort[j] = 0.0;
        }
        rec.push(follower_lane, ch.follower_js, static_cast<uint32_t>(follower_cycles), now, now,
                 js);
      }
    }
    ++follower_cycles;
    (void)world.step(world.timestep_s() * std::round(1e-3 / world.timestep_s()));
  });

  // --- Run. ---
  const bool tty = o.progress && isatty(STDERR_FILENO) != 0;
  const int64_t chunk_ns = o.live != nullptr ? 100'000'000 : 5 * core::kNsPerS;
  for (int64_t done = 0; done < total_ns; done += chunk_ns) {
    if (o.stop != nullptr && o.stop->load()) break;
    scheduler.run_for(std::min(chunk_ns, total_ns - done));
    if (tty) {
      fmt::print(stderr, "\r  simulated {:6.1f} / {:.1f} s  ({})   ",
                 core::ns_to_s(done + chunk_ns), core::ns_to_s(total_ns), plan[current].label);
    }
  }
  if (tty) fmt::print(stderr, "\n");
  for (auto& h : hands) h->deactivate();
  for (auto& arm : arms) arm->stop();

  r.wall_s = static_cast<double>(wall.now_ns() - wall_start) * 1e-9;
  const record::RecorderStats stats = rec.stop();
  r.recording = rec.path();
  r.simulated_s = core::ns_to_s(clock.now_ns() - sim_start);
  r.realtime_factor = r.wall_s > 0 ? r.simulated_s / r.wall_s : 0.0;
  r.missed_deadlines = missed;
  r.missed_by_loop = missed_loop;
  r.overruns_by_loop = overruns_loop;
  r.max_late_ms_by_loop = {static_cast<double>(max_late_ns[0]) * 1e-6,
                           static_cast<double>(max_late_ns[1]) * 1e-6};
  r.recorded = stats.written;
  r.record_dropped = stats.dropped();
  for (const auto& c : channel) {
    r.link_published += c.stats().published;
    r.link_delivered += c.stats().delivered;
  }
  for (const auto& st : fault_stage) {
    if (!st) continue;
    const link::FaultStats& f = st->stats();
    r.link_fault_in_flight += st->pending();
    link::FaultStats& t = r.link_faults;
    t.pushed += f.pushed;
    t.delivered += f.delivered;
    t.lost_random += f.lost_random;
    t.lost_burst += f.lost_burst;
    t.lost_stopped += f.lost_stopped;
    t.lost_overflow += f.lost_overflow;
    t.lost_oversize += f.lost_oversize;
    t.duplicated += f.duplicated;
    t.reordered += f.reordered;
    t.corrupted_bit_flip += f.corrupted_bit_flip;
    t.corrupted_truncate += f.corrupted_truncate;
    t.corrupted_extend += f.corrupted_extend;
    t.restarts += f.restarts;
    t.clock_steps += f.clock_steps;
  }
  r.follower_lag_s = lag_s;
  for (std::size_t a = 0; a < 2; ++a) {
    r.alignment_F_W[a] = (a == 0 ? fcfg.right : fcfg.left).alignment_F_W;
    r.scale[a] = arms[a]->adapter().scale();
  }
  return r;
}

}  // namespace openmaster::app
