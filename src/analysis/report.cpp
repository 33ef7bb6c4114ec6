#include "analysis/report.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <future>
#include <numeric>

#include "analysis/svg.hpp"

namespace openmaster::analysis {

namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

// Commanded target restricted to samples that actually command motion (not holding).
Trajectory engaged_targets(const TargetSeries& tg) {
  Trajectory tr;
  for (std::size_t i = 0; i < tg.t_ns.size(); ++i) {
    if (tg.hold[i] == 0) tr.push(tg.t_ns[i], tg.tip_F.p_m[i]);
  }
  return tr;
}

// The empirical CDF of speeds (m/s), drawn in mm/s with at most ~400 points.
void add_cdf(SvgPlot& p, std::vector<double> v, const char* color, const std::string& label) {
  if (v.empty()) return;
  sort_values(v);
  std::vector<double> xs, ys;
  const std::size_t step = std::max<std::size_t>(1, v.size() / 400);
  for (std::size_t i = 0; i < v.size(); i += step) {
    xs.push_back(v[i] * 1e3);
    ys.push_back(static_cast<double>(i + 1) / static_cast<double>(v.size()));
  }
  p.line(xs, ys, color, label);
}

nlohmann::json stats_json(const ErrorStats& s, double scale) {
  return {{"count", s.count},
          {"mean", s.mean * scale},
          {"median", s.median * scale},
          {"p95", s.p95 * scale},
          {"max", s.max * scale}};
}

nlohmann::json timing_json(const StreamTiming& t) {
  return {{"samples", t.samples},
          {"largest_gap_ms", t.largest_gap_s * 1e3},
          {"gaps_over_20ms", t.gaps_over_20ms},
          {"expected", t.expected},
          {"lost", t.lost},
          {"duplicated", t.duplicated},
          {"reordered", t.reordered}};
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  sort_values(v);
  return percentile_sorted(v, 0.5);
}

const char* kColors[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"};

}  // namespace

HandAnalysis analyze_hand(const HandData& hand, const AnalysisOptions& options) {
  HandAnalysis a;
  a.side = hand.side;
  a.has_master = hand.has_master();
  a.has_follower = hand.has_follower();
  a.has_wrist = hand.has_wrist();
  a.has_received = hand.has_received();
  if (a.has_received) {
    a.received_timing = stream_timing(hand.received.received_ns, &hand.received.seq);
  }
  if (a.has_follower) {
    {  // First: its sorted copy is gone before the delay searches make theirs.
      std::vector<double> rcm = hand.follower.rcm_deviation_m;
      sort_values(rcm);
      a.rcm_deviation_p99_m = percentile_sorted(rcm, 0.99);
      a.rcm_deviation_m = error_stats(std::move(rcm));
    }
    // The roll's delay search on the second core beside the tip's (each result as alone).
    auto roll = std::async(std::launch::async, [&]() -> TrackingResult {
      if (hand.target.roll_rad.empty() || hand.follower.roll_rad.empty()) return {};
      TrackingOptions ro = options.tracking;
      ro.min_speed_m_s = options.roll_rate_min_rad_s;
      return analyze_angle_tracking({hand.target.t_ns, hand.target.roll_rad},
                                    {hand.follower.tip_F.t_ns, hand.follower.roll_rad}, ro);
    });
    const Trajectory commanded = engaged_targets(hand.target);
    // A stalled follower (tip frozen while the streams go on) is reported, not averaged in.
    const std::vector<StallInterval> stalls = detect_stalls(hand, options.stalls);
    a.in_vivo.stalls = stalls;
    a.tracking = stalls.empty()
                     ? analyze_tracking(commanded, hand.follower.tip_F, options.tracking)
                     : analyze_tracking(commanded, without_intervals(hand.follower.tip_F, stalls),
                                        options.tracking);
    for (const Segment& seg : hand.segments) {
      TrackingOptions o = options.tracking;
      o.t_begin_ns = seg.t_begin_ns;
      o.t_end_ns = seg.t_end_ns;
      SegmentTracking st;
      st.label = seg.label;
      st.result.delay_s = a.tracking.delay_s;
      st.result.raw = error_stats(aligned_errors(commanded, hand.follower.tip_F, 0.0, o));
      st.result.aligned =
          error_stats(aligned_errors(commanded, hand.follower.tip_F, a.tracking.delay_s, o));
      a.segments.push_back(st);
    }
    a.roll = roll.get();
    a.target_timing = stream_timing(hand.target.t_ns, nullptr);
    a.follower_timing = stream_timing(hand.follower.tip_F.t_ns, nullptr);
  }
  if (a.has_master) {
    a.master_timing = stream_timing(hand.master.t_ns, &hand.master.seq);
    a.releases = clutch_releases(hand, options.clutch);
    a.operator_side = operator_metrics(hand, options.operator_side);
    a.dead_time_s = dead_times_s(hand);
    a.dead_time = error_stats(a.dead_time_s);
    a.in_vivo = in_vivo(hand, a.releases, a.tracking, a.in_vivo.stalls, options.operator_side,
                        options.tracking);
  }
  if (a.has_wrist) a.wrist = wrist_summary(hand.wrist);
  return a;
}

SessionAnalysis analyze_session(const SessionData& data, const AnalysisOptions& options) {
  SessionAnalysis out;
  out.notes = data.notes;
  out.true_follower_lag_s = data.true_follower_lag_s;
  for (const HandData& hand : data.hands) out.hands.push_back(analyze_hand(hand, options));
  if (data.practice.any()) {
    out.has_task = true;
    out.task = analyze_task(data.practice);
  }
  return out;
}

namespace {

nlohmann::json task_json(const TaskMetrics& t) {
  nlohmann::json j;
  nlohmann::json tasks = nlohmann::json::array();
  for (const TaskRecord& r : t.tasks) {
    nlohmann::json k{{"name", r.name},
                     {"arm", r.arm},
                     {"completed", r.completed},
                     {"started_s", r.started_s},
                     {"completed_s", r.completed_s},
                     {"time_s", r.time_s()}};
    if (r.name == "pick_and_place") {
      k["piece"] = r.piece;
      k["attempts"] = r.attempts;
      k["max_lift_mm"] = r.max_lift_m * 1e3;
    } else {
      k["max_displacement_mm"] = r.max_displacement_m * 1e3;
      k["peak_force_n"] = r.peak_force_n;
      k["force_ok"] = r.force_ok;
    }
    tasks.push_back(k);
  }
  j["tasks"] = tasks;
  j["completed"] = t.completed;
  j["grasp_attempts"] = t.grasp_attempts;
  j["grasp_successes"] = t.grasp_successes;
  j["objects_dropped"] = t.objects_dropped;
  j["tissue_force_n"] = {{"peak", t.tissue_force_peak_n},
                         {"mean_in_contact", t.tissue_force_mean_n}};
  j["force_threshold_n"] = t.force_threshold_n;
  j["time_over_force_threshold_s"] = t.time_over_threshold_s;
  j["retraction_target_mm"] = t.retraction_target_m * 1e3;
  j["instrument_collisions"] = t.instrument_collisions;
  nlohmann::json closures = nlohmann::json::object();
  for (std::size_t a = 0; a < t.arms.size() && a < t.jaw_closures.size(); ++a) {
    closures[t.arms[a]] = t.jaw_closures[a];
  }
  j["jaw_closures"] = closures;
  return j;
}

}  // namespace

nlohmann::json in_vivo_json(const HandAnalysis& a) {
  const InVivo& v = a.in_vivo;
  nlohmann::json j;
  nlohmann::json stalls = nlohmann::json::array();
  double total = 0.0;
  for (const auto& st : v.stalls) {
    const double d = static_cast<double>(st.t_end_ns - st.t_begin_ns) * 1e-9;
    total += d;
    stalls.push_back({{"t_begin_ns", st.t_begin_ns},
                      {"duration_s", d},
                      {"target_motion_mm", st.target_motion_m * 1e3}});
  }
  j["stalls"] = {{"count", v.stalls.size()},
                 {"total_s", total},
                 {"intervals", stalls},
                 {"excluded_from", "tracking, residual_vs_tip_speed"}};
  j["reanchoring"] = {{"valid_releases", v.valid_releases},
                      {"drift_under_1mm", v.reanchored_under_1mm}};
  if (v.representative.release >= 0) {
    const ReleaseEvent& e = a.releases[static_cast<std::size_t>(v.representative.release)];
    j["representative_release"] = {{"index", v.representative.release},
                                   {"t_release_ns", e.t_release_ns},
                                   {"released_s", v.representative.engage_s},
                                   {"hand_repositioning_mm", e.hand_repositioning_m * 1e3},
                                   {"instrument_motion_mm", e.instrument_motion_release_m * 1e3}};
  }
  nlohmann::json bins = nlohmann::json::array();
  for (const auto& b : v.residual_by_speed) {
    bins.push_back({{"tip_speed_lo_mm_s", b.lo_mm_s},
                    {"tip_speed_hi_mm_s", b.hi_mm_s >= 1e8 ? -1.0 : b.hi_mm_s},
                    {"n", b.residual_m.count},
                    {"median_mm", b.residual_m.median * 1e3},
                    {"p95_mm", b.residual_m.p95 * 1e3}});
  }
  j["residual_vs_tip_speed"] = bins;
  std::vector<double> ranges;
  nlohmann::json per = nlohmann::json::array();
  for (const auto& e : v.roll) {
    ranges.push_back(e.range_deg);
    per.push_back({{"t_begin_s", e.t_begin_s},
                   {"duration_s", e.duration_s},
                   {"range_deg", e.range_deg},
                   {"active_share", e.active_share}});
  }
  j["roll_use"] = {{"engagements", v.roll.size()},
                   {"median_range_deg", ranges.empty() ? 0.0 : error_stats(ranges).median},
                   {"per_engagement", per}};
  j["grasp_stability"] = {
      {"windows", v.grasp_windows},
      {"stable", v.grasp_stable_windows},
      {"share", v.grasp_windows > 0 ? static_cast<double>(v.grasp_stable_windows) /
                                          static_cast<double>(v.grasp_windows)
                                    : 0.0}};
  return j;
}

nlohmann::json to_json(const SessionAnalysis& analysis, const ReferenceComparison* reference) {
  nlohmann::json doc;
  doc["notes"] = analysis.notes;
  if (analysis.true_follower_lag_s >= 0)
    doc["true_follower_lag_ms"] = analysis.true_follower_lag_s * 1e3;
  for (const HandAnalysis& a : analysis.hands) {
    nlohmann::json h;
    h["has_master"] = a.has_master;
    h["has_follower"] = a.has_follower;
    h["has_wrist"] = a.has_wrist;
    if (a.has_follower) {
      h["tip_error_mm"] = {{"raw_mean", a.tracking.raw.mean * 1e3},
                           {"raw_median", a.tracking.raw.median * 1e3},
                           {"raw_p95", a.tracking.raw.p95 * 1e3},
                           {"aligned_mean", a.tracking.aligned.mean * 1e3},
                           {"aligned_median", a.tracking.aligned.median * 1e3},
                           {"aligned_p95", a.tracking.aligned.p95 * 1e3},
                           {"samples", a.tracking.aligned.count}};
      h["delay_ms"] = a.tracking.delay_s * 1e3;
      nlohmann::json segs = nlohmann::json::object();
      for (const auto& s : a.segments) {
        segs[s.label] = {{"raw", stats_json(s.result.raw, 1e3)},
                         {"aligned", stats_json(s.result.aligned, 1e3)}};
      }
      h["segments_mm"] = segs;
      h["roll_error_deg"] = {{"delay_ms", a.roll.delay_s * 1e3},
                             {"aligned", stats_json(a.roll.aligned, kRadToDeg)}};
      h["rcm_deviation_mm"] = {{"mean", a.rcm_deviation_m.mean * 1e3},
                               {"p99", a.rcm_deviation_p99_m * 1e3},
                               {"max", a.rcm_deviation_m.max * 1e3}};
      h["timing"]["target"] = timing_json(a.target_timing);
      h["timing"]["follower"] = timing_json(a.follower_timing);
    }
    if (a.has_master) {
      std::vector<double> jumps, drift, repos, after, latency;
      std::size_t excluded = 0;
      nlohmann::json events = nlohmann::json::array();
      for (const auto& e : a.releases) {
        events.push_back({{"t_release_s", static_cast<double>(e.t_release_ns) * 1e-9},
                          {"t_engage_s", static_cast<double>(e.t_engage_ns) * 1e-9},
                          {"hand_repositioning_mm", e.hand_repositioning_m * 1e3},
                          {"instrument_motion_release_mm", e.instrument_motion_release_m * 1e3},
                          {"reengage_jump_um", e.reengage_jump_m * 1e6},
                          {"instrument_motion_after_mm", e.instrument_motion_after_m * 1e3},
                          {"pedal_latency_ms", e.pedal_latency_s * 1e3},
                          {"excluded", e.excluded},
                          {"excluded_why", e.excluded_why}});
        if (e.excluded) {
          ++excluded;
          continue;
        }
        jumps.push_back(e.reengage_jump_m * 1e6);
        drift.push_back(e.instrument_motion_release_m * 1e3);
        repos.push_back(e.hand_repositioning_m * 1e3);
        after.push_back(e.instrument_motion_after_m * 1e3);
        if (e.pedal_latency_s >= 0) latency.push_back(e.pedal_latency_s * 1e3);
      }
      h["clutch"] = {{"releases", a.releases.size() - excluded},
                     {"excluded", excluded},
                     {"reengage_jump_um_median", median(jumps)},
                     {"release_drift_mm_median", median(drift)},
                     {"hand_repositioning_mm_median", median(repos)},
                     {"motion_after_reengage_mm_median", median(after)},
                     {"pedal_latency_ms_max",
                      latency.empty() ? 0.0 : *std::max_element(latency.begin(), latency.end())},
                     {"events", events}};
      h["timing"]["master_state"] = timing_json(a.master_timing);
      h["dead_time_ms"] = stats_json(a.dead_time, 1e3);
      const auto& o = a.operator_side;
      h["operator"] = {{"console_time_s", o.console_time_s},
                       {"engaged_time_s", o.engaged_time_s},
                       {"clutch_releases_per_min", o.clutch_releases_per_min},
                       {"hand_recentring_mm", o.hand_recentring_m * 1e3},
                       {"manipulating_share", o.manipulating_share},
                       {"grip_movements_per_engaged_min", o.grip_movements_per_engaged_min},
                       {"handle_angular_speed_deg_s", o.handle_angular_speed_rad_s * kRadToDeg}};
    }
    // Packet accounting of what the follower side received (after the link and any injected
    // faults); the console's published stream is timing.master_state.
    if (a.has_received) h["timing"]["master_state_received"] = timing_json(a.received_timing);
    if (a.has_wrist) {
      h["wrist"] = {{"duty", a.wrist.duty},
                    {"copper_loss_w", a.wrist.copper_loss_w},
                    {"max_temp_c", a.wrist.max_temp_c},
                    {"protection_events", a.wrist.protection_events}};
    }
    if (a.has_master) h["in_vivo"] = in_vivo_json(a);
    doc[a.side] = h;
  }
  // Both hands together: the counts summed, the windows pooled.
  {
    nlohmann::json both;
    std::size_t valid = 0, under = 0, windows = 0, stable = 0, stalls = 0;
    double stalled_s = 0.0;
    for (const HandAnalysis& a : analysis.hands) {
      valid += a.in_vivo.valid_releases;
      under += a.in_vivo.reanchored_under_1mm;
      windows += a.in_vivo.grasp_windows;
      stable += a.in_vivo.grasp_stable_windows;
      stalls += a.in_vivo.stalls.size();
      for (const auto& st : a.in_vivo.stalls)
        stalled_s += static_cast<double>(st.t_end_ns - st.t_begin_ns) * 1e-9;
    }
    both["reanchoring"] = {{"valid_releases", valid}, {"drift_under_1mm", under}};
    both["grasp_stability"] = {
        {"windows", windows},
        {"stable", stable},
        {"share", windows > 0 ? static_cast<double>(stable) / static_cast<double>(windows) : 0.0}};
    both["stalls"] = {{"count", stalls}, {"total_s", stalled_s}};
    doc["in_vivo_both_hands"] = both;
  }
  if (reference != nullptr) {
    nlohmann::json r;
    r["recordings"] = reference->recordings;
    auto metric_json = [](const MetricComparison& m) {
      nlohmann::json j = {
          {"name", m.name},       {"value", m.value},     {"median", m.reference.median},
          {"q1", m.reference.q1}, {"q3", m.reference.q3}, {"n", m.reference.n},
          {"z_iqr", m.z}};
      if (m.reference_windows.n > 0) {
        j["reference_windows"] = {{"median", m.reference_windows.median},
                                  {"q1", m.reference_windows.q1},
                                  {"q3", m.reference_windows.q3},
                                  {"n", m.reference_windows.n}};
      }
      if (m.session_windows.n > 0) {
        j["session_windows"] = {{"median", m.session_windows.median},
                                {"q1", m.session_windows.q1},
                                {"q3", m.session_windows.q3},
                                {"iqr", m.session_windows.q3 - m.session_windows.q1},
                                {"n", m.session_windows.n},
                                {"z_q1_median_q3", m.session_windows_z}};
      }
      return j;
    };
    for (const auto& m : reference->metrics) r["metrics"].push_back(metric_json(m));
    for (const auto& h : reference->hands) {
      nlohmann::json mh = nlohmann::json::array();
      for (const auto& m : h.metrics) mh.push_back(metric_json(m));
      r["hands"][h.side] = mh;
    }
    if (!reference->pooled_hand_speed.empty()) {
      r["pooled_hand_speed_quantiles_m_s"] = reference->pooled_hand_speed;
      r["pooled_tip_speed_quantiles_m_s"] = reference->pooled_tip_speed;
    }
    doc["reference"] = r;
  }
  if (analysis.has_task) doc["task"] = task_json(analysis.task);
  return doc;
}

std::string render_table(const SessionAnalysis& analysis) {
  std::string out;
  for (const HandAnalysis& a : analysis.hands) {
    out += fmt::format("── {} hand ──\n", a.side);
    if (a.has_follower) {
      out += fmt::format(
          "  tip tracking        delay {:6.1f} ms   raw mean {:5.2f} mm   aligned mean {:5.2f} mm  "
          "p95 {:5.2f} mm\n",
          a.tracking.delay_s * 1e3, a.tracking.raw.mean * 1e3, a.tracking.aligned.mean * 1e3,
          a.tracking.aligned.p95 * 1e3);
      for (const auto& s : a.segments) {
        out += fmt::format(
            "    {:<16}  raw mean {:5.2f} mm   aligned mean {:5.2f} mm  p95 {:5.2f} mm  (n={})\n",
            s.label, s.result.raw.mean * 1e3, s.result.aligned.mean * 1e3,
            s.result.aligned.p95 * 1e3, s.result.aligned.count);
      }
      out += fmt::format("  RCM deviation       p99 {:.3f} mm   max {:.3f} mm\n",
                         a.rcm_deviation_p99_m * 1e3, a.rcm_deviation_m.max * 1e3);
    } else {
      out += "  (no follower data)\n";
    }
    if (a.has_master) {
      std::vector<double> jumps, drift, repos;
      std::size_t valid = 0;
      for (const auto& e : a.releases) {
        if (e.excluded) continue;
        ++valid;
        jumps.push_back(e.reengage_jump_m * 1e6);
        drift.push_back(e.instrument_motion_release_m * 1e3);
        repos.push_back(e.hand_repositioning_m * 1e3);
      }
      out += fmt::format(
          "  clutch              {} releases   hand moved {:5.1f} mm   tip drift {:5.3f} mm   "
          "re-engage jump {:6.2f} um (medians)\n",
          valid, median(repos), median(drift), median(jumps));
      out += fmt::format(
          "  timing published    largest gap {:5.1f} ms   gaps>20ms {}   lost {}   dead time p50 "
          "{:5.2f} ms max {:5.2f} ms\n",
          a.master_timing.largest_gap_s * 1e3, a.master_timing.gaps_over_20ms, a.master_timing.lost,
          a.dead_time.median * 1e3, a.dead_time.max * 1e3);
    }
    if (a.has_received) {
      const StreamTiming& rx = a.received_timing;
      out += fmt::format(
          "  timing received     largest gap {:5.1f} ms   gaps>20ms {}   lost {}   duplicated {}   "
          "reordered {}\n",
          rx.largest_gap_s * 1e3, rx.gaps_over_20ms, rx.lost, rx.duplicated, rx.reordered);
    }
    if (a.has_wrist) {
      out += fmt::format(
          "  wrist               duty {:4.1f} %   copper loss {:5.3f} W   max temp {:5.1f} °C   "
          "protection events {}\n",
          a.wrist.duty * 100, a.wrist.copper_loss_w, a.wrist.max_temp_c, a.wrist.protection_events);
    }
  }
  if (analysis.has_task) {
    const TaskMetrics& t = analysis.task;
    out += fmt::format("── practice tasks: {} of {} completed ──\n", t.completed, t.tasks.size());
    for (const TaskRecord& r : t.tasks) {
      const std::string what =
          r.name == "pick_and_place"
              ? fmt::format("pick-and-place piece {} ({}): lifted {:.1f} mm, {} attempt(s)",
                            r.piece, r.arm, r.max_lift_m * 1e3, r.attempts)
              : fmt::format("retraction ({}): displaced {:.1f} mm, peak force {:.2f} N{}", r.arm,
                            r.max_displacement_m * 1e3, r.peak_force_n,
                            r.force_ok ? "" : " (over the threshold)");
      out += r.completed ? fmt::format("  {:<66} done in {:5.1f} s\n", what, r.time_s())
                         : fmt::format("  {:<66} not completed\n", what);
    }
    out += fmt::format(
        "  grasps {}/{}   dropped {}   tissue force peak {:.2f} N mean {:.2f} N, {:.2f} s over "
        "{:.1f} N   instrument collisions {}\n",
        t.grasp_successes, t.grasp_attempts, t.objects_dropped, t.tissue_force_peak_n,
        t.tissue_force_mean_n, t.time_over_threshold_s, t.force_threshold_n,
        t.instrument_collisions);
  }
  for (const auto& n : analysis.notes) out += "note: " + n + "\n";
  return out;
}

namespace {

// The in-vivo panels of a hand: a representative release, the residual against tip speed, roll
// use per engagement, grasp stability; stalls said and drawn.
std::string render_in_vivo(const HandAnalysis& a, const HandData& d) {
  std::string body;
  const InVivo& iv = a.in_vivo;
  for (const auto& st : iv.stalls) {
    body += fmt::format(
        "<p class=\"note\">{} hand: the follower's tip stalled for {:.2f} s at {:.1f} s while "
        "the target moved {:.1f} mm (left out of the tracking figures)</p>\n",
        html_escape(a.side), static_cast<double>(st.t_end_ns - st.t_begin_ns) * 1e-9,
        static_cast<double>(st.t_begin_ns - d.master.t_ns.front()) * 1e-9,
        st.target_motion_m * 1e3);
  }
  if (!iv.stalls.empty()) {
    SvgPlot st("Follower stalls (" + a.side + "): tip frozen while the target moved", "start (s)",
               "duration (s)");
    std::vector<double> t, dur;
    for (const auto& stall : iv.stalls) {
      t.push_back(static_cast<double>(stall.t_begin_ns - d.master.t_ns.front()) * 1e-9);
      dur.push_back(static_cast<double>(stall.t_end_ns - stall.t_begin_ns) * 1e-9);
    }
    st.points(t, dur, "#d62728", "stall");
    body += st.render();
  }
  if (iv.representative.t_s.size() > 1) {
    SvgPlot rel(fmt::format("Representative release ({}): {} of {} valid releases drifted < 1 mm",
                            a.side, iv.reanchored_under_1mm, iv.valid_releases),
                "time from release (s)", "displacement (mm)");
    rel.line(iv.representative.t_s, iv.representative.hand_mm, kColors[0], "hand");
    rel.line(iv.representative.t_s, iv.representative.tip_mm, kColors[3], "instrument tip");
    body += rel.render();
  }
  if (!iv.residual_by_speed.empty()) {
    SvgPlot res("Tracking residual against commanded tip speed (" + a.side + ")",
                "tip speed bin (mm/s)", "residual (mm)");
    std::vector<std::string> cats;
    std::vector<double> med, p95;
    for (const auto& b : iv.residual_by_speed) {
      cats.push_back(b.hi_mm_s >= 1e8 ? fmt::format("{:.0f}+", b.lo_mm_s)
                                      : fmt::format("{:.0f}-{:.0f}", b.lo_mm_s, b.hi_mm_s));
      med.push_back(b.residual_m.median * 1e3);
      p95.push_back(b.residual_m.p95 * 1e3);
    }
    res.bars(cats, p95, "#bbbbbb", "p95");
    res.bars(cats, med, kColors[0], "median");
    body += res.render();
  }
  if (!iv.roll.empty()) {
    SvgPlot roll("Roll use per engagement (" + a.side + ")", "engagement", "roll range (deg)");
    std::vector<std::string> cats;
    std::vector<double> range;
    for (std::size_t i = 0; i < iv.roll.size(); ++i) {
      cats.push_back(std::to_string(i + 1));
      range.push_back(iv.roll[i].range_deg);
    }
    roll.bars(cats, range, kColors[2], "commanded roll range");
    body += roll.render();
  }
  if (iv.grasp_windows > 0) {
    SvgPlot g("Grasp stability (" + a.side + "): 1-s engaged windows without a grip movement", "",
              "share of windows (%)");
    g.bars({"stable"},
           {100.0 * static_cast<double>(iv.grasp_stable_windows) /
            static_cast<double>(iv.grasp_windows)},
           kColors[4], fmt::format("{} of {}", iv.grasp_stable_windows, iv.grasp_windows));
    body += g.render();
  }
  return body;
}

// Hand- and tip-speed CDFs; against the reference, each reference recording thin and grey, the
// pooled curve and the hand's own (the paper's in-vivo panels).
std::string render_speed_cdfs(const HandAnalysis& a, const ReferenceComparison* reference) {
  std::string body;
  // CDFs of hand and tip speed.
  if (reference == nullptr) {
    SvgPlot cdf("Hand and commanded tip speed CDF (" + a.side + ")", "speed (mm/s)", "fraction");
    cdf.y_range(0, 1);
    add_cdf(cdf, a.operator_side.hand_speed_m_s, kColors[0], "hand");
    add_cdf(cdf, a.operator_side.tip_speed_m_s, kColors[4], "commanded tip");
    body += cdf.render();
  } else {
    // Against the reference (the paper's in-vivo panels): each reference recording's curve
    // thin and grey, the pooled curve, this hand's.
    SvgPlot hand_cdf("Hand speed CDF against the reference (" + a.side + ")", "speed (mm/s)",
                     "fraction");
    SvgPlot tip_cdf("Commanded tip speed CDF against the reference (" + a.side + ")",
                    "speed (mm/s)", "fraction");
    hand_cdf.y_range(0, 1);
    tip_cdf.y_range(0, 1);
    const auto add_to = add_cdf;
    for (const auto& r : reference->reference_hand_speed) add_to(hand_cdf, r, "#cccccc", "");
    for (const auto& r : reference->reference_tip_speed) add_to(tip_cdf, r, "#cccccc", "");
    add_to(hand_cdf, reference->pooled_hand_speed, "#555555", "reference pooled");
    add_to(tip_cdf, reference->pooled_tip_speed, "#555555", "reference pooled");
    add_to(hand_cdf, a.operator_side.hand_speed_m_s, kColors[0], "this hand");
    add_to(tip_cdf, a.operator_side.tip_speed_m_s, kColors[4], "this hand");
    body += hand_cdf.render();
    body += tip_cdf.render();
  }
  return body;
}

}  // namespace

std::string render_hand_html(const HandAnalysis& a, const HandData& d,
                             const ReferenceComparison* reference) {
  std::string body;
  auto section = [&](const std::string& heading) {
    body += "<h2>" + html_escape(heading) + "</h2>\n";
  };
  section(a.side + " hand");
  if (a.has_follower) {
    // Error over time, raw vs aligned (each trace streamed into the plot: the errors of a long
    // session are many).
    SvgPlot err("Tip error over time (" + a.side + ")", "time (s)", "error (mm)");
    const double t0 =
        d.follower.tip_F.t_ns.empty() ? 0.0 : static_cast<double>(d.follower.tip_F.t_ns.front());
    {
      const Trajectory commanded = engaged_targets(d.target);
      TrackingOptions o;
      o.min_speed_m_s = -1.0;  // every sample, for the trace
      const auto trace = [&](double delay_s, const char* color, const std::string& label) {
        // Counted first, so the plot keeps only the samples it draws.
        std::size_t n = 0;
        for_each_aligned_error(commanded, d.follower.tip_F, delay_s, o,
                               [&](int64_t, double) { ++n; });
        SvgPlot::Line line = err.begin_line(n);
        for_each_aligned_error(commanded, d.follower.tip_F, delay_s, o, [&](int64_t t, double e) {
          line.add((static_cast<double>(t) - t0) * 1e-9, e * 1e3);
        });
        err.line(std::move(line), color, label);
      };
      trace(0.0, kColors[1], "raw");
      trace(a.tracking.delay_s, kColors[0],
            fmt::format("aligned ({:.0f} ms)", a.tracking.delay_s * 1e3));
    }
    body += err.render();
    // Residual statistics per segment.
    SvgPlot res("Delay-aligned residuals per motion (" + a.side + ")", "motion", "error (mm)");
    std::vector<std::string> cats;
    std::vector<double> mean, p95;
    for (const auto& s : a.segments) {
      cats.push_back(s.label);
      mean.push_back(s.result.aligned.mean * 1e3);
      p95.push_back(s.result.aligned.p95 * 1e3);
    }
    if (cats.empty()) {
      cats.push_back("session");
      mean.push_back(a.tracking.aligned.mean * 1e3);
      p95.push_back(a.tracking.aligned.p95 * 1e3);
    }
    res.bars(cats, mean, kColors[0], "mean");
    res.bars(cats, p95, kColors[3], "p95");
    body += res.render();
  } else {
    body += "<p class=\"note\">No follower channels: tracking sections skipped.</p>\n";
  }
  if (a.has_master) {
    SvgPlot clutch("Clutch re-anchoring (" + a.side + ")", "hand repositioning (mm)",
                   "instrument motion (mm)");
    std::vector<double> x, during, after;
    for (const auto& e : a.releases) {
      if (e.excluded) continue;
      x.push_back(e.hand_repositioning_m * 1e3);
      during.push_back(e.instrument_motion_release_m * 1e3);
      after.push_back(e.instrument_motion_after_m * 1e3);
    }
    clutch.points(x, during, kColors[0], "during release");
    clutch.points(x, after, kColors[3], "after re-engagement");
    body += clutch.render();
    // Dead-time histogram.
    SvgPlot hist("Master-state publication → target update (" + a.side + ")", "dead time (ms)",
                 "count");
    if (!a.dead_time_s.empty()) {
      const double mx =
          std::max(1e-3, *std::max_element(a.dead_time_s.begin(), a.dead_time_s.end()));
      const int bins = 40;
      std::vector<double> counts(bins, 0.0), centers(bins);
      for (double v : a.dead_time_s) {
        const int b = std::min(bins - 1, static_cast<int>(v / mx * bins));
        counts[static_cast<std::size_t>(std::max(0, b))] += 1;
      }
      std::vector<double> xs, ys;
      for (int b = 0; b < bins; ++b) {
        const double lo = mx * b / bins * 1e3, hi = mx * (b + 1) / bins * 1e3;
        xs.insert(xs.end(), {lo, lo, hi, hi});
        ys.insert(ys.end(), {0.0, counts[static_cast<std::size_t>(b)],
                             counts[static_cast<std::size_t>(b)], 0.0});
      }
      hist.line(xs, ys, kColors[2], "samples");
    }
    body += hist.render();
    body += render_in_vivo(a, d);
    body += render_speed_cdfs(a, reference);
  }
  if (a.has_wrist) {
    SvgPlot temp("Wrist motor temperature (" + a.side + ")", "time (s)", "temperature (°C)");
    std::vector<double> t, t0v, t1v;
    const double start = static_cast<double>(d.wrist.t_ns.front());
    for (std::size_t i = 0; i < d.wrist.t_ns.size(); ++i) {
      t.push_back((static_cast<double>(d.wrist.t_ns[i]) - start) * 1e-9);
      t0v.push_back(d.wrist.temperature_c[i].x());
      t1v.push_back(d.wrist.temperature_c[i].y());
    }
    temp.line(t, t0v, kColors[0], "q7 axis");
    temp.line(t, t1v, kColors[3], "q8 axis");
    temp.hline(48.0, "#d62728", "48 °C protection");
    body += temp.render();
    SvgPlot duty("Wrist current-flow duty and copper loss (" + a.side + ")", "", "value");
    duty.bars({"duty (%)", "copper loss (W×10)"}, {a.wrist.duty * 100, a.wrist.copper_loss_w * 10},
              kColors[2], "session");
    body += duty.render();
  }
  return body;
}

std::string render_html(const SessionAnalysis& analysis, const SessionData& data,
                        const std::string& title, const ReferenceComparison* reference) {
  std::vector<std::string> hands;
  for (std::size_t h = 0; h < analysis.hands.size() && h < data.hands.size(); ++h) {
    hands.push_back(render_hand_html(analysis.hands[h], data.hands[h], reference));
  }
  return assemble_html(analysis, hands, title, reference);
}

std::string assemble_html(const SessionAnalysis& analysis, const std::vector<std::string>& hands,
                          const std::string& title, const ReferenceComparison* reference) {
  std::string body;
  auto section = [&](const std::string& heading) {
    body += "<h2>" + html_escape(heading) + "</h2>\n";
  };
  for (const auto& n : analysis.notes) body += "<p class=\"note\">" + html_escape(n) + "</p>\n";
  for (const std::string& h : hands) body += h;
  if (analysis.has_task && !analysis.task.plot_t_s.empty()) {
    const TaskMetrics& t = analysis.task;
    section("Practice tasks");
    SvgPlot f("Tissue contact force (the larger of the instruments')", "time (s)", "force (N)");
    f.line(t.plot_t_s, t.plot_force_n, kColors[0], "force");
    if (t.force_threshold_n > 0.0) f.hline(t.force_threshold_n, "#c00", "threshold");
    body += f.render();
    std::vector<double> mm;
    for (double d : t.plot_displacement_m) mm.push_back(d * 1e3);
    SvgPlot d("Sac displacement (largest element)", "time (s)", "displacement (mm)");
    d.line(t.plot_t_s, mm, kColors[4], "displacement");
    if (t.retraction_target_m > 0.0) d.hline(t.retraction_target_m * 1e3, "#080", "target");
    body += d.render();
  }
  if (reference != nullptr && !reference->hands.empty()) {
    section("Operator-side metrics against the reference");
    for (std::size_t hi = 0; hi < reference->hands.size(); ++hi) {
      const HandComparison& hc = reference->hands[hi];
      SvgPlot z("Normalised metrics, " + hc.side + " hand ((x − median)/IQR, n = " +
                    std::to_string(reference->recordings) + " recordings)",
                "metric", "IQR units");
      std::vector<std::string> cats;
      std::vector<double> zs, wq1, wq3, idx;
      for (std::size_t i = 0; i < hc.metrics.size(); ++i) {
        cats.push_back(std::to_string(i + 1));
        zs.push_back(hc.metrics[i].z);
        if (hc.metrics[i].session_windows.n > 0) {
          idx.push_back(static_cast<double>(i));
          wq1.push_back(hc.metrics[i].session_windows_z[0]);
          wq3.push_back(hc.metrics[i].session_windows_z[2]);
        }
      }
      z.bars(cats, zs, kColors[hi % 2 == 0 ? 0 : 3], "whole session");
      if (!idx.empty()) {
        z.points(idx, wq1, "#333333", "2-min windows: q1");
        z.points(idx, wq3, "#999999", "2-min windows: q3");
      }
      z.hline(-0.5, "#999", "IQR");
      z.hline(0.5, "#999", "");
      body += z.render();
      body += "<ol>";
      for (const auto& m : hc.metrics) {
        std::string windows;
        if (m.session_windows.n > 0) {
          windows = fmt::format("; over {} 2-min windows median {:.3g}, IQR {:.3g}–{:.3g}",
                                m.session_windows.n, m.session_windows.median, m.session_windows.q1,
                                m.session_windows.q3);
        }
        body += fmt::format(
            "<li>{}: {:.3g} (reference median {:.3g}, IQR {:.3g}–{:.3g}) → {:+.2f} IQR{}</li>",
            html_escape(m.name), m.value, m.reference.median, m.reference.q1, m.reference.q3, m.z,
            windows);
      }
      body += "</ol>\n";
    }
  }
  const std::string table = render_table(analysis);
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" +
         html_escape(title) +
         "</title><style>body{font-family:sans-serif;margin:24px;max-width:1400px}"
         "svg.plot{margin:6px;border:1px solid #ddd}.note{color:#a60}"
         "pre{background:#f6f6f6;padding:8px}</style></head><body>\n<h1>" +
         html_escape(title) + "</h1>\n<pre>" + html_escape(table) + "</pre>\n" + body +
         "</body></html>\n";
}

}  // namespace openmaster::analysis
