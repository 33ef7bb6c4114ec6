#include "link/fault_stage.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

namespace openmaster::link {

namespace {

constexpr std::size_t kSeqOffset = 8;    // MasterState.seq, uint32 little-endian
constexpr std::size_t kStampOffset = 0;  // MasterState.stamp_ns, int64 little-endian

void put_u32(uint8_t* p, uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t get_u32(const uint8_t* p) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(p[i]) << (8 * i);
  return v;
}
void put_i64(uint8_t* p, int64_t v) {
  const auto u = static_cast<uint64_t>(v);
  for (int i = 0; i < 8; ++i) p[i] = static_cast<uint8_t>(u >> (8 * i));
}
int64_t get_i64(const uint8_t* p) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(p[i]) << (8 * i);
  return static_cast<int64_t>(v);
}

// Occurrence of a (possibly periodic) window [at + k·period, at + k·period + length) containing
// t: k, or −1 when t is outside every window.
int64_t window_index(int64_t t, int64_t at, int64_t length, int64_t period) {
  if (at < 0 || t < at || length <= 0) return -1;
  const int64_t rel = t - at;
  if (period <= 0) return rel < length ? 0 : -1;
  return rel % period < length ? rel / period : -1;
}

[[noreturn]] void bad(std::string_view item, const std::string& expected) {
  throw std::invalid_argument("fault spec item '" + std::string(item) + "': expected " + expected);
}

double parse_probability(std::string_view item, std::string_view text) {
  double v = 0.0;
  const auto* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end || !(v >= 0.0 && v <= 1.0)) {
    bad(item, "a probability in [0, 1], got '" + std::string(text) + "'");
  }
  return v;
}

uint64_t parse_unsigned(std::string_view item, std::string_view text) {
  uint64_t v = 0;
  const auto* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, v);
  if (r.ec != std::errc() || r.ptr != end) {
    bad(item, "an unsigned integer, got '" + std::string(text) + "'");
  }
  return v;
}

int64_t parse_duration_item(std::string_view item, std::string_view text) {
  try {
    return parse_duration_ns(text);
  } catch (const std::invalid_argument&) {
    bad(item, "a duration with a unit (ns, us, ms, s, min), got '" + std::string(text) + "'");
  }
}

// "AT+LEN[/PERIOD]"
void parse_window(std::string_view item, std::string_view text, int64_t& at, int64_t& length,
                  int64_t& period) {
  std::string_view rest = text;
  period = 0;
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    period = parse_duration_item(item, rest.substr(slash + 1));
    rest = rest.substr(0, slash);
  }
  const auto plus = rest.find('+');
  if (plus == std::string_view::npos) bad(item, "AT+LENGTH[/PERIOD], e.g. 40s+2s");
  at = parse_duration_item(item, rest.substr(0, plus));
  length = parse_duration_item(item, rest.substr(plus + 1));
}

std::string duration_text(int64_t ns) { return std::to_string(ns) + "ns"; }

}  // namespace

int64_t parse_duration_ns(std::string_view text) {
  if (text.empty()) throw std::invalid_argument("empty duration");
  std::size_t unit_at = text.size();
  while (unit_at > 0 && std::isalpha(static_cast<unsigned char>(text[unit_at - 1])) != 0) {
    --unit_at;
  }
  const std::string_view number = text.substr(0, unit_at);
  const std::string_view unit = text.substr(unit_at);
  double scale = 0.0;
  if (unit == "ns") {
    scale = 1.0;
  } else if (unit == "us") {
    scale = 1e3;
  } else if (unit == "ms") {
    scale = 1e6;
  } else if (unit == "s") {
    scale = 1e9;
  } else if (unit == "min") {
    scale = 60e9;
  } else {
    throw std::invalid_argument("duration '" + std::string(text) + "' lacks a unit");
  }
  std::string_view digits = number;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  double v = 0.0;
  const auto* end = digits.data() + digits.size();
  const auto r = std::from_chars(digits.data(), end, v);
  if (digits.empty() || r.ec != std::errc() || r.ptr != end || !std::isfinite(v)) {
    throw std::invalid_argument("bad duration '" + std::string(text) + "'");
  }
  const double ns = std::round(v * scale);
  if (std::abs(ns) > 9.2e18) throw std::invalid_argument("duration out of range");
  return static_cast<int64_t>(ns);
}

bool FaultConfig::any() const {
  return loss > 0.0 || (burst_samples > 0 && burst_period_ns > 0) || delay_ns > 0 ||
         jitter_ns > 0 || duplicate > 0.0 || reorder > 0.0 || corrupt > 0.0 ||
         (stop_at_ns >= 0 && stop_for_ns > 0) || restart_at_ns >= 0 ||
         (clock_step_at_ns >= 0 && clock_step_ns != 0);
}

void FaultConfig::validate() const {
  auto prob = [](const char* name, double p) {
    if (!(p >= 0.0 && p <= 1.0)) {
      throw std::invalid_argument(std::string("FaultConfig.") + name +
                                  ": expected a probability in [0, 1], got " + std::to_string(p));
    }
  };
  auto nonneg = [](const char* name, int64_t v) {
    if (v < 0) {
      throw std::invalid_argument(std::string("FaultConfig.") + name + ": expected >= 0 ns, got " +
                                  std::to_string(v));
    }
  };
  prob("loss", loss);
  prob("duplicate", duplicate);
  prob("reorder", reorder);
  prob("corrupt", corrupt);
  nonneg("burst_period_ns", burst_period_ns);
  nonneg("delay_ns", delay_ns);
  nonneg("jitter_ns", jitter_ns);
  nonneg("reorder_delay_ns", reorder_delay_ns);
  nonneg("stop_for_ns", stop_for_ns);
  nonneg("stop_period_ns", stop_period_ns);
  nonneg("restart_gap_ns", restart_gap_ns);
  nonneg("restart_period_ns", restart_period_ns);
  nonneg("clock_step_period_ns", clock_step_period_ns);
  if (burst_samples > 0 && burst_period_ns <= 0) {
    throw std::invalid_argument("FaultConfig.burst_period_ns: expected > 0 with burst_samples > 0");
  }
  if (stop_period_ns > 0 && stop_for_ns >= stop_period_ns) {
    throw std::invalid_argument("FaultConfig.stop_for_ns: expected < stop_period_ns");
  }
  if (restart_period_ns > 0 && restart_gap_ns >= restart_period_ns) {
    throw std::invalid_argument("FaultConfig.restart_gap_ns: expected < restart_period_ns");
  }
}

FaultConfig parse_fault_spec(std::string_view spec) {
  FaultConfig c;
  if (spec.empty() || spec == "none") return c;
  std::size_t at = 0;
  while (at <= spec.size()) {
    const std::size_t comma = std::min(spec.find(',', at), spec.size());
    const std::string_view item = spec.substr(at, comma - at);
    at = comma + 1;
    if (item.empty()) {
      if (comma >= spec.size()) break;
      bad(item, "key=value");
    }
    const auto eq = item.find('=');
    if (eq == std::string_view::npos) bad(item, "key=value");
    const std::string_view key = item.substr(0, eq);
    const std::string_view value = item.substr(eq + 1);
    if (key == "seed") {
      c.seed = parse_unsigned(item, value);
    } else if (key == "loss") {
      c.loss = parse_probability(item, value);
    } else if (key == "burst") {
      const auto a = value.find('@');
      if (a == std::string_view::npos) bad(item, "N@PERIOD, e.g. 5@30s");
      const uint64_t n = parse_unsigned(item, value.substr(0, a));
      if (n > std::numeric_limits<uint32_t>::max()) bad(item, "a burst length below 2^32");
      c.burst_samples = static_cast<uint32_t>(n);
      c.burst_period_ns = parse_duration_item(item, value.substr(a + 1));
      if (c.burst_period_ns <= 0) bad(item, "a positive period");
    } else if (key == "delay") {
      c.delay_ns = parse_duration_item(item, value);
    } else if (key == "jitter") {
      c.jitter_ns = parse_duration_item(item, value);
    } else if (key == "dup") {
      c.duplicate = parse_probability(item, value);
    } else if (key == "reorder") {
      c.reorder = parse_probability(item, value);
    } else if (key == "reorder_delay") {
      c.reorder_delay_ns = parse_duration_item(item, value);
    } else if (key == "corrupt") {
      c.corrupt = parse_probability(item, value);
    } else if (key == "stop") {
      parse_window(item, value, c.stop_at_ns, c.stop_for_ns, c.stop_period_ns);
    } else if (key == "restart") {
      parse_window(item, value, c.restart_at_ns, c.restart_gap_ns, c.restart_period_ns);
    } else if (key == "clock_step") {
      std::string_view rest = value;
      c.clock_step_period_ns = 0;
      if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
        c.clock_step_period_ns = parse_duration_item(item, rest.substr(slash + 1));
        rest = rest.substr(0, slash);
      }
      const auto colon = rest.find(':');
      if (colon == std::string_view::npos) bad(item, "AT:±STEP[/PERIOD], e.g. 60s:+50ms");
      c.clock_step_at_ns = parse_duration_item(item, rest.substr(0, colon));
      c.clock_step_ns = parse_duration_item(item, rest.substr(colon + 1));
    } else {
      bad(item,
          "one of the keys seed, loss, burst, delay, jitter, dup, reorder, reorder_delay, "
          "corrupt, stop, restart, clock_step");
    }
    if (comma >= spec.size()) break;
  }
  try {
    c.validate();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument("fault spec '" + std::string(spec) + "': " + e.what());
  }
  return c;
}

std::string to_fault_spec(const FaultConfig& c) {
  if (!c.any()) return "none";
  std::vector<std::string> items;
  auto num = [](double v) {
    char buf[64];
    const auto r = std::to_chars(buf, buf + sizeof(buf), v);
    return std::string(buf, r.ptr);
  };
  items.push_back("seed=" + std::to_string(c.seed));
  if (c.loss > 0) items.push_back("loss=" + num(c.loss));
  if (c.burst_samples > 0 && c.burst_period_ns > 0) {
    items.push_back("burst=" + std::to_string(c.burst_samples) + "@" +
                    duration_text(c.burst_period_ns));
  }
  if (c.delay_ns > 0) items.push_back("delay=" + duration_text(c.delay_ns));
  if (c.jitter_ns > 0) items.push_back("jitter=" + duration_text(c.jitter_ns));
  if (c.duplicate > 0) items.push_back("dup=" + num(c.duplicate));
  if (c.reorder > 0) items.push_back("reorder=" + num(c.reorder));
  items.push_back("reorder_delay=" + duration_text(c.reorder_delay_ns));
  if (c.corrupt > 0) items.push_back("corrupt=" + num(c.corrupt));
  auto window = [&](const char* key, int64_t at, int64_t len, int64_t period) {
    if (at < 0) return;
    std::string s = std::string(key) + "=" + duration_text(at) + "+" + duration_text(len);
    if (period > 0) s += "/" + duration_text(period);
    items.push_back(s);
  };
  window("stop", c.stop_at_ns, c.stop_for_ns, c.stop_period_ns);
  window("restart", c.restart_at_ns, c.restart_gap_ns, c.restart_period_ns);
  if (c.clock_step_at_ns >= 0) {
    std::string s = "clock_step=" + duration_text(c.clock_step_at_ns) + ":" +
                    (c.clock_step_ns >= 0 ? "+" : "") + duration_text(c.clock_step_ns);
    if (c.clock_step_period_ns > 0) s += "/" + duration_text(c.clock_step_period_ns);
    items.push_back(s);
  }
  std::string out;
  for (const auto& i : items) out += (out.empty() ? "" : ",") + i;
  return out;
}

FaultStage::FaultStage(const FaultConfig& config)
    : cfg_(config),
      slots_(std::make_unique<Slot[]>(kFaultMaxPending)),
      heap_(std::make_unique<uint16_t[]>(kFaultMaxPending)),
      free_(std::make_unique<uint16_t[]>(kFaultMaxPending)) {
  static_assert(kFaultMaxPending <= std::numeric_limits<uint16_t>::max());
  cfg_.validate();
  reset();
}

FaultStage::~FaultStage() = default;

void FaultStage::reset() {
  stats_ = FaultStats{};
  // splitmix64 seeding so that nearby seeds give unrelated streams.
  rng_ = cfg_.seed * 0x9E3779B97F4A7C15ULL + 0xD1B54A32D192ED03ULL;
  started_ = false;
  t0_ns_ = 0;
  order_ = 0;
  next_burst_ns_ = cfg_.burst_period_ns;
  burst_left_ = 0;
  handled_restart_ = -1;
  have_seq_offset_ = false;
  seq_offset_ = 0;
  clock_steps_applied_ = 0;
  heap_size_ = 0;
  free_size_ = kFaultMaxPending;
  for (std::size_t i = 0; i < kFaultMaxPending; ++i) {
    free_[i] = static_cast<uint16_t>(kFaultMaxPending - 1 - i);
  }
}

uint64_t FaultStage::next_u64() noexcept {
  // splitmix64
  uint64_t z = (rng_ += 0x9E3779B97F4A7C15ULL);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

double FaultStage::next_unit() noexcept {
  return static_cast<double>(next_u64() >> 11) * 0x1.0p-53;
}

bool FaultStage::chance(double p) noexcept { return next_unit() < p; }

int64_t FaultStage::uniform_ns(int64_t max_ns) noexcept {
  if (max_ns <= 0) {
    (void)next_u64();  // keep the draw count fixed
    return 0;
  }
  return static_cast<int64_t>(next_u64() % (static_cast<uint64_t>(max_ns) + 1));
}

int FaultStage::push(std::span<const uint8_t> bytes, int64_t now_ns) noexcept {
  ++stats_.pushed;
  const uint64_t index = stats_.pushed - 1;
  if (!started_) {
    started_ = true;
    t0_ns_ = now_ns;
  }
  const int64_t t = now_ns - t0_ns_;

  // Fixed draws per sample: the loss pattern does not depend on which other faults are on.
  const double u_loss = next_unit();
  const double u_dup = next_unit();
  const double u_reorder = next_unit();
  const double u_corrupt = next_unit();
  const int64_t jitter_a = uniform_ns(cfg_.jitter_ns);
  const int64_t jitter_b = uniform_ns(cfg_.jitter_ns);

  if (bytes.size() > kFaultMaxBytes) {
    ++stats_.lost_oversize;
    return 0;
  }
  // Publisher stopped / restarting: nothing is published at all.
  if (window_index(t, cfg_.stop_at_ns, cfg_.stop_for_ns, cfg_.stop_period_ns) >= 0) {
    ++stats_.lost_stopped;
    return 0;
  }
  bool rebase = false;
  if (cfg_.restart_at_ns >= 0 && t >= cfg_.restart_at_ns) {
    const int64_t gap = std::max<int64_t>(cfg_.restart_gap_ns, 0);
    if (window_index(t, cfg_.restart_at_ns, gap, cfg_.restart_period_ns) >= 0) {
      ++stats_.lost_stopped;
      return 0;
    }
    const int64_t k =
        cfg_.restart_period_ns > 0 ? (t - cfg_.restart_at_ns) / cfg_.restart_period_ns : 0;
    if (k > handled_restart_) {
      handled_restart_ = k;
      rebase = true;
      ++stats_.restarts;
    }
  }
  // Bursts.
  if (cfg_.burst_samples > 0 && cfg_.burst_period_ns > 0) {
    while (t >= next_burst_ns_) {
      burst_left_ = cfg_.burst_samples;
      next_burst_ns_ += cfg_.burst_period_ns;
    }
    if (burst_left_ > 0) {
      --burst_left_;
      ++stats_.lost_burst;
      return 0;
    }
  }
  if (u_loss < cfg_.loss) {
    ++stats_.lost_random;
    return 0;
  }

  // The sample as the (restarted, clock-stepped) publisher sends it.
  std::array<uint8_t, kFaultMaxBytes> buf{};
  std::memcpy(buf.data(), bytes.data(), bytes.size());
  const std::size_t size = bytes.size();
  if (size >= kSeqOffset + 4) {
    const uint32_t seq = get_u32(buf.data() + kSeqOffset);
    if (rebase) {
      seq_offset_ = seq;
      have_seq_offset_ = true;
    }
    if (have_seq_offset_) put_u32(buf.data() + kSeqOffset, seq - seq_offset_);
  }
  int64_t publish_ns = now_ns;
  if (cfg_.clock_step_at_ns >= 0 && cfg_.clock_step_ns != 0 && t >= cfg_.clock_step_at_ns) {
    const int64_t steps = cfg_.clock_step_period_ns > 0
                              ? (t - cfg_.clock_step_at_ns) / cfg_.clock_step_period_ns + 1
                              : 1;
    if (steps > clock_steps_applied_) {
      stats_.clock_steps += static_cast<uint64_t>(steps - clock_steps_applied_);
      clock_steps_applied_ = steps;
    }
    const int64_t shift = steps * cfg_.clock_step_ns;
    publish_ns += shift;
    if (size >= kStampOffset + 8) {
      put_i64(buf.data() + kStampOffset, get_i64(buf.data() + kStampOffset) + shift);
    }
  }

  FaultMark mark;
  mark.index = index;
  int64_t due = now_ns + cfg_.delay_ns + jitter_a;
  if (u_reorder < cfg_.reorder) {
    mark.reordered = true;
    due += cfg_.reorder_delay_ns;
    ++stats_.reordered;
  }
  const bool corrupt_it = u_corrupt < cfg_.corrupt;
  const bool dup = u_dup < cfg_.duplicate;

  const int first = enqueue(std::span<const uint8_t>(buf.data(), size), publish_ns, due, mark);
  if (first < 0) return 0;
  int copies = 1;
  if (corrupt_it) corrupt(slots_[first]);
  if (dup) {
    const Slot& s = slots_[first];
    FaultMark m2 = s.mark;
    m2.duplicate = true;
    std::array<uint8_t, kFaultMaxBytes> copy{};
    std::memcpy(copy.data(), s.bytes.data(), s.size);
    const std::size_t n = s.size;
    const int64_t due2 = s.due_ns + 1 + (jitter_b > jitter_a ? jitter_b - jitter_a : 0);
    if (enqueue(std::span<const uint8_t>(copy.data(), n), publish_ns, due2, m2) >= 0) {
      ++stats_.duplicated;
      ++copies;
    }
  }
  return copies;
}

int FaultStage::enqueue(std::span<const uint8_t> bytes, int64_t publish_ns, int64_t due_ns,
                        const FaultMark& mark) noexcept {
  if (free_size_ == 0) {
    ++stats_.lost_overflow;
    return -1;
  }
  const uint16_t idx = free_[--free_size_];
  Slot& s = slots_[idx];
  s.due_ns = due_ns;
  s.order = order_++;
  s.publish_ns = publish_ns;
  s.size = static_cast<uint32_t>(bytes.size());
  s.mark = mark;
  std::memcpy(s.bytes.data(), bytes.data(), bytes.size());
  heap_push(idx);
  return idx;
}

void FaultStage::corrupt(Slot& s) noexcept {
  auto kind = static_cast<CorruptKind>(1 + next_u64() % 3);
  if (s.size == 0) kind = CorruptKind::kExtend;
  if (kind == CorruptKind::kExtend && s.size >= kFaultMaxBytes) kind = CorruptKind::kTruncate;
  switch (kind) {
    case CorruptKind::kBitFlip: {
      const int flips = 1 + static_cast<int>(next_u64() % 3);
      for (int i = 0; i < flips; ++i) {
        const uint64_t r = next_u64();
        s.bytes[r % s.size] ^= static_cast<uint8_t>(1U << ((r >> 32) % 8));
      }
      ++stats_.corrupted_bit_flip;
      break;
    }
    case CorruptKind::kTruncate:
      s.size = static_cast<uint32_t>(next_u64() % s.size);
      ++stats_.corrupted_truncate;
      break;
    case CorruptKind::kExtend: {
      const uint32_t room = static_cast<uint32_t>(kFaultMaxBytes) - s.size;
      const uint32_t extra = 1 + static_cast<uint32_t>(next_u64() % room);
      for (uint32_t i = 0; i < extra; ++i) s.bytes[s.size + i] = static_cast<uint8_t>(next_u64());
      s.size += extra;
      ++stats_.corrupted_extend;
      break;
    }
    case CorruptKind::kNone:
      break;
  }
  s.mark.corrupt = kind;
}

int64_t FaultStage::next_due_ns() const {
  return heap_size_ == 0 ? std::numeric_limits<int64_t>::max() : slots_[heap_[0]].due_ns;
}

bool FaultStage::less(uint16_t a, uint16_t b) const noexcept {
  const Slot& x = slots_[a];
  const Slot& y = slots_[b];
  return x.due_ns != y.due_ns ? x.due_ns < y.due_ns : x.order < y.order;
}

void FaultStage::heap_push(uint16_t idx) noexcept {
  std::size_t i = heap_size_++;
  heap_[i] = idx;
  while (i > 0) {
    const std::size_t parent = (i - 1) / 2;
    if (!less(heap_[i], heap_[parent])) break;
    std::swap(heap_[i], heap_[parent]);
    i = parent;
  }
}

void FaultStage::heap_pop() noexcept {
  heap_[0] = heap_[--heap_size_];
  std::size_t i = 0;
  for (;;) {
    const std::size_t l = 2 * i + 1;
    const std::size_t r = l + 1;
    std::size_t m = i;
    if (l < heap_size_ && less(heap_[l], heap_[m])) m = l;
    if (r < heap_size_ && less(heap_[r], heap_[m])) m = r;
    if (m == i) break;
    std::swap(heap_[i], heap_[m]);
    i = m;
  }
}

}  // namespace openmaster::link
