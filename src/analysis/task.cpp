#include "analysis/task.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>

namespace openmaster::analysis {

namespace {

// Index of the last sample at or before t (0 when t precedes them all); `hint` moves forward.
std::size_t at_or_before(const std::vector<int64_t>& t_ns, int64_t t, std::size_t& hint) {
  while (hint + 1 < t_ns.size() && t_ns[hint + 1] <= t) ++hint;
  return hint;
}

struct Attempt {
  int piece = -1;
  bool success = false;
};

struct Context {
  const PracticeData& p;
  int64_t t0 = 0;  // the first practice sample, ns
  std::size_t pieces = 0;
  double rest_z = 0.0;  // a resting piece's centre height, m
  [[nodiscard]] double secs(int64_t t) const { return static_cast<double>(t - t0) * 1e-9; }
};

// Per arm: jaw closures, grasp attempts and their outcome (counted in m), drops; each piece's
// attempts, first attempt and highest lift (in place).
void arm_events(const Context& c, TaskMetrics& m, std::vector<TaskRecord>& place) {
  const PracticeData& p = c.p;
  const std::size_t pieces = c.pieces;
  const auto secs = [&](int64_t t) { return c.secs(t); };
  const double rest_z = c.rest_z;
  m.arms = p.arms;
  m.jaw_closures.assign(p.arms.size(), 0);
  for (std::size_t a = 0; a < p.instrument.size(); ++a) {
    const InstrumentSeries& s = p.instrument[a];
    if (s.size() == 0) continue;
    bool armed = s.jaw_command_rad.front() > kOpenRad;
    Attempt attempt;
    int held_prev = -1, lost = 0, lost_piece = -1;
    double held_lift = 0.0;  // m, the held piece's lift at the last sample it was held
    bool lost_while_closed = false;
    std::size_t hint = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      const double cmd = s.jaw_command_rad[i];
      const bool have_pieces = pieces > 0 && !p.objects_t_ns.empty();
      const std::size_t o = have_pieces ? at_or_before(p.objects_t_ns, s.t_ns[i], hint) : 0;
      if (cmd > kOpenRad) {
        if (attempt.piece >= 0 && attempt.success) ++m.grasp_successes;
        attempt = {};
        armed = true;
      } else if (armed && cmd < kClosedRad) {
        armed = false;
        ++m.jaw_closures[a];
        // A grasp attempt when the jaws close at a piece.
        double best = kNearM;
        for (std::size_t k = 0; have_pieces && k < pieces; ++k) {
          const double d = (p.piece_S_m[o][k] - s.grip_S_m[i]).norm();
          if (d <= best) {
            best = d;
            attempt.piece = static_cast<int>(k);
          }
        }
        if (attempt.piece >= 0) {
          ++m.grasp_attempts;
          TaskRecord& r = place[static_cast<std::size_t>(attempt.piece)];
          ++r.attempts;
          if (r.started_s < 0.0) r.started_s = secs(s.t_ns[i]);
          if (r.arm.empty()) r.arm = p.arms[a];
        }
      }
      const int held = s.held_piece[i];
      if (have_pieces && held >= 0 && static_cast<std::size_t>(held) < pieces) {
        const double lift = p.piece_S_m[o][static_cast<std::size_t>(held)].z() - rest_z;
        TaskRecord& r = place[static_cast<std::size_t>(held)];
        r.max_lift_m = std::max(r.max_lift_m, lift);
        if (attempt.piece == held && lift >= kLiftedM) attempt.success = true;
        held_lift = lift;
      }
      // Drops: the held piece out of the jaws for 50 ms while they stay closed, from a height
      // (its lift at the last sample it was held).
      if (held_prev >= 0 && held != held_prev && lost == 0) {
        lost_piece = held_prev;
        lost_while_closed = cmd < kClosedRad && held_lift >= kDropHeightM;
      }
      if (lost_piece >= 0) {
        if (held == lost_piece) {
          lost = 0;
          lost_piece = -1;
        } else if (++lost == 5) {
          if (lost_while_closed) ++m.objects_dropped;
          lost = 0;
          lost_piece = -1;
        }
      }
      held_prev = held;
    }
    if (attempt.piece >= 0 && attempt.success) ++m.grasp_successes;
  }
}

// Completion: in the target zone, resting, out of the jaws, after a lift of 2 cm.
void completions(const Context& c, std::vector<TaskRecord>& place) {
  const PracticeData& p = c.p;
  const std::size_t pieces = c.pieces;
  const auto secs = [&](int64_t t) { return c.secs(t); };
  std::vector<std::size_t> hints(p.instrument.size(), 0);
  for (std::size_t o = 0; o < p.objects_t_ns.size(); ++o) {
    for (std::size_t k = 0; k < pieces; ++k) {
      TaskRecord& r = place[k];
      if (r.completed || r.max_lift_m < kCarriedM || p.piece_in_target[o][k] == 0) continue;
      bool held = false;
      for (std::size_t a = 0; a < p.instrument.size(); ++a) {
        const auto& s = p.instrument[a];
        if (s.size() == 0) continue;
        held |=
            s.held_piece[at_or_before(s.t_ns, p.objects_t_ns[o], hints[a])] == static_cast<int>(k);
      }
      if (held) continue;
      r.completed = true;
      r.completed_s = secs(p.objects_t_ns[o]);
    }
  }
}

// Tissue force (the larger of the arms' per sample), time over the threshold, the retraction
// record, instrument collisions and the report's plot series.
void tissue_and_contacts(const Context& c, TaskMetrics& m) {
  const PracticeData& p = c.p;
  const auto secs = [&](int64_t t) { return c.secs(t); };
  std::size_t n = std::numeric_limits<std::size_t>::max();
  for (const auto& s : p.instrument) n = std::min(n, s.size());
  if (p.instrument.empty()) n = 0;
  double sum = 0.0;
  std::size_t in_contact = 0;
  bool touching = false;
  double first_contact_s = -1.0;
  std::size_t thint = 0;
  TaskRecord retraction;
  retraction.name = "retraction";
  double completed_at = -1.0;
  if (!p.tissue_t_ns.empty() && p.retraction_target_m > 0.0) {
    for (std::size_t j = 0; j < p.tissue_t_ns.size(); ++j) {
      retraction.max_displacement_m =
          std::max(retraction.max_displacement_m, p.tissue_max_displacement_m[j]);
      if (completed_at < 0.0 && p.tissue_max_displacement_m[j] >= p.retraction_target_m) {
        completed_at = secs(p.tissue_t_ns[j]);
      }
    }
  }
  std::vector<double> force_by_arm(p.instrument.size(), 0.0);
  double contact_off_s = 0.0;
  bool retraction_over = false;
  for (std::size_t i = 0; i < n; ++i) {
    double f = 0.0;
    bool touch = false;
    for (std::size_t a = 0; a < p.instrument.size(); ++a) {
      f = std::max(f, p.instrument[a].tissue_force_n[i]);
      force_by_arm[a] += p.instrument[a].tissue_force_n[i];
      touch |= p.instrument[a].touches_other[i] != 0;
    }
    const int64_t t = p.instrument.front().t_ns[i];
    const double dt =
        i + 1 < n ? static_cast<double>(p.instrument.front().t_ns[i + 1] - t) * 1e-9 : 0.0;
    m.tissue_force_peak_n = std::max(m.tissue_force_peak_n, f);
    if (f > kContactN) {
      sum += f;
      ++in_contact;
      if (first_contact_s < 0.0) first_contact_s = secs(t);
    }
    if (p.force_threshold_n > 0.0 && f > p.force_threshold_n) m.time_over_threshold_s += dt;
    // The retraction's contact: from the start to the end of the contact it was completed in.
    if (completed_at >= 0.0 && secs(t) > completed_at) {
      contact_off_s = f > kContactN ? 0.0 : contact_off_s + dt;
      if (contact_off_s >= 0.2) retraction_over = true;
    }
    if (!retraction_over) {
      retraction.peak_force_n = std::max(retraction.peak_force_n, f);
      if (p.force_threshold_n > 0.0 && f > p.force_threshold_n) retraction.force_ok = false;
    }
    if (touch && !touching) ++m.instrument_collisions;
    touching = touch;
    if (i % 10 == 0) {
      m.plot_t_s.push_back(secs(t));
      m.plot_force_n.push_back(f);
      m.plot_displacement_m.push_back(
          p.tissue_t_ns.empty()
              ? 0.0
              : p.tissue_max_displacement_m[at_or_before(p.tissue_t_ns, t, thint)]);
    }
  }
  m.tissue_force_mean_n = in_contact > 0 ? sum / static_cast<double>(in_contact) : 0.0;
  if (!p.tissue_t_ns.empty() && p.retraction_target_m > 0.0) {
    retraction.started_s = first_contact_s;
    retraction.completed = completed_at >= 0.0 && first_contact_s >= 0.0;
    retraction.completed_s = retraction.completed ? completed_at : -1.0;
    const auto most = std::max_element(force_by_arm.begin(), force_by_arm.end());
    if (most != force_by_arm.end() && *most > 0.0) {
      retraction.arm = p.arms[static_cast<std::size_t>(most - force_by_arm.begin())];
    }
    m.tasks.push_back(retraction);
  }
}

}  // namespace

TaskMetrics analyze_task(const PracticeData& p) {
  TaskMetrics m;
  m.force_threshold_n = p.force_threshold_n;
  m.retraction_target_m = p.retraction_target_m;
  if (!p.any()) return m;
  int64_t t0 = std::numeric_limits<int64_t>::max();
  for (const auto& s : p.instrument) {
    if (!s.t_ns.empty()) t0 = std::min(t0, s.t_ns.front());
  }
  if (!p.objects_t_ns.empty()) t0 = std::min(t0, p.objects_t_ns.front());
  if (!p.tissue_t_ns.empty()) t0 = std::min(t0, p.tissue_t_ns.front());
  const Context c{p, t0, p.piece_S_m.empty() ? 0 : p.piece_S_m.front().size(),
                  p.board_top_m + p.piece_half_size_m};
  // Pick-and-place records, one per piece (kept when the piece was ever attempted).
  std::vector<TaskRecord> place(c.pieces);
  for (std::size_t k = 0; k < c.pieces; ++k) {
    place[k].name = "pick_and_place";
    place[k].piece = static_cast<int>(k);
  }
  arm_events(c, m, place);
  completions(c, place);
  for (auto& r : place) {
    if (r.attempts > 0) m.tasks.push_back(r);
  }
  tissue_and_contacts(c, m);
  for (const auto& r : m.tasks) m.completed += r.completed ? 1 : 0;
  return m;
}

}  // namespace openmaster::analysis
