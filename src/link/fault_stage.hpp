#pragma once
// Link fault stage: a deterministic, allocation-free fault injector that sits between a
// publisher and a subscriber and works on wire bytes with timestamps. It is placed in front of
// an InprocChannel (stage output → channel.publish) or behind any receiver (DDS reader output →
// stage.push, stage.pop → decode), so the receiver runs its normal decode and validation on
// whatever the stage lets through.
//
// Faults (all off by default; times are relative to the first sample pushed, t = 0):
//   loss          independent loss, probability per sample
//   burst         N consecutive samples lost, once per period (first burst at one period)
//   delay/jitter  constant extra delay plus a uniform [0, jitter] extra delay per copy; with
//                 jitter > sample period samples overtake each other (as on a best-effort link)
//   dup           probability per sample of a second copy (delivered 1 ns after the first)
//   reorder       probability per sample of an extra reorder_delay, so later samples overtake it
//   corrupt       probability per sample of one corruption: bit flips (1–3 bits), truncation
//                 to a shorter size, or extension with random bytes (wrong size)
//   stop          the publisher is silent for a span (optionally repeating)
//   restart       the publisher is silent for a gap, then comes back with its sequence counter
//                 reset to 0 (the MasterState seq field at byte 8 is rewritten)
//   clock_step    the sender clock steps by a signed amount at a time (optionally repeating):
//                 the MasterState stamp (byte 0) and the delivered publish stamp move by it
//
// Compact spec (parse_fault_spec), comma-separated key=value, durations with a unit
// (ns, us, ms, s, min), probabilities as plain numbers in [0, 1]:
//   "loss=0.01,burst=5@30s,delay=2ms,jitter=1ms,dup=0.001,reorder=0.001,reorder_delay=10ms,
//    corrupt=0.001,stop=40s+2s,restart=90s+500ms,clock_step=60s:+50ms,seed=7"
//   burst=N@PERIOD            stop=AT+LENGTH[/PERIOD]      restart=AT+GAP[/PERIOD]
//   clock_step=AT:±STEP[/PERIOD]
// "none" or "" is the all-off config.
//
// Deterministic for a seed: the same config and the same push/pop sequence deliver the same
// bytes at the same times. Single-threaded (push and pop from one thread, or externally
// serialised). Storage is fixed at construction (kFaultMaxPending samples of up to
// kFaultMaxBytes bytes); push/pop never allocate and never block.

#include <array>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>

namespace openmaster::link {

inline constexpr std::size_t kFaultMaxBytes = 192;     // largest sample carried, bytes
inline constexpr std::size_t kFaultMaxPending = 2048;  // samples in flight in the stage

struct FaultConfig {
  uint64_t seed = 1;                      // PRNG seed
  double loss = 0.0;                      // independent loss probability per sample, [0, 1]
  uint32_t burst_samples = 0;             // samples lost per burst (0 = no bursts)
  int64_t burst_period_ns = 0;            // one burst per period, first at t = period, ns
  int64_t delay_ns = 0;                   // constant extra delay, ns
  int64_t jitter_ns = 0;                  // uniform extra delay [0, jitter], ns
  double duplicate = 0.0;                 // probability per sample of a duplicate copy
  double reorder = 0.0;                   // probability per sample of a late delivery
  int64_t reorder_delay_ns = 10'000'000;  // extra delay of a reordered sample, ns
  double corrupt = 0.0;                   // probability per sample of a corrupted payload
  int64_t stop_at_ns = -1;                // publisher stops at this time (−1 = never), ns
  int64_t stop_for_ns = 0;                // length of the silence, ns
  int64_t stop_period_ns = 0;             // repeat period (0 = once), ns
  int64_t restart_at_ns = -1;             // publisher restarts at this time (−1 = never), ns
  int64_t restart_gap_ns = 0;             // silence before it comes back, ns
  int64_t restart_period_ns = 0;          // repeat period (0 = once), ns
  int64_t clock_step_at_ns = -1;          // sender clock steps at this time (−1 = never), ns
  int64_t clock_step_ns = 0;              // signed step, ns
  int64_t clock_step_period_ns = 0;       // repeat period (0 = once), ns

  // True when any fault is enabled.
  [[nodiscard]] bool any() const;
  // Throws std::invalid_argument naming the field when a value is out of range.
  void validate() const;

  template <class V>
  void visit(V& v) {
    v("seed", seed);
    v("loss", loss);
    v("burst_samples", burst_samples);
    v("burst_period_ns", burst_period_ns);
    v("delay_ns", delay_ns);
    v("jitter_ns", jitter_ns);
    v("duplicate", duplicate);
    v("reorder", reorder);
    v("reorder_delay_ns", reorder_delay_ns);
    v("corrupt", corrupt);
    v("stop_at_ns", stop_at_ns);
    v("stop_for_ns", stop_for_ns);
    v("stop_period_ns", stop_period_ns);
    v("restart_at_ns", restart_at_ns);
    v("restart_gap_ns", restart_gap_ns);
    v("restart_period_ns", restart_period_ns);
    v("clock_step_at_ns", clock_step_at_ns);
    v("clock_step_ns", clock_step_ns);
    v("clock_step_period_ns", clock_step_period_ns);
  }
};

// Parses the compact spec above; throws std::invalid_argument naming the item and what was
// expected. The result is validated.
FaultConfig parse_fault_spec(std::string_view spec);
// Writes a spec that parses back to the same config ("none" when nothing is enabled).
std::string to_fault_spec(const FaultConfig& config);
// Parses "2ms", "1.5s", "-50ms", "300us", "10ns", "2min" to ns; throws std::invalid_argument.
int64_t parse_duration_ns(std::string_view text);

enum class CorruptKind : uint8_t { kNone = 0, kBitFlip, kTruncate, kExtend };

// What the stage did to one delivered copy (passed to three-argument pop callbacks).
struct FaultMark {
  bool duplicate = false;  // the second copy of a duplicated sample
  bool reordered = false;  // delayed by reorder_delay
  CorruptKind corrupt = CorruptKind::kNone;
  uint64_t index = 0;  // index of the pushed sample this copy came from (0-based)
};

struct FaultStats {
  uint64_t pushed = 0;     // samples offered by the publisher
  uint64_t delivered = 0;  // copies handed to the subscriber
  uint64_t lost_random = 0;
  uint64_t lost_burst = 0;
  uint64_t lost_stopped = 0;   // dropped while the publisher was stopped or restarting
  uint64_t lost_overflow = 0;  // stage full (more than kFaultMaxPending in flight)
  uint64_t lost_oversize = 0;  // sample larger than kFaultMaxBytes
  uint64_t duplicated = 0;
  uint64_t reordered = 0;
  uint64_t corrupted_bit_flip = 0;
  uint64_t corrupted_truncate = 0;
  uint64_t corrupted_extend = 0;
  uint64_t restarts = 0;
  uint64_t clock_steps = 0;
  [[nodiscard]] uint64_t lost() const {
    return lost_random + lost_burst + lost_stopped + lost_overflow + lost_oversize;
  }
  [[nodiscard]] uint64_t corrupted() const {
    return corrupted_bit_flip + corrupted_truncate + corrupted_extend;
  }
  // Field-wise sum (e.g. both hands' stages).
  FaultStats& operator+=(const FaultStats& o) noexcept {
    pushed += o.pushed;
    delivered += o.delivered;
    lost_random += o.lost_random;
    lost_burst += o.lost_burst;
    lost_stopped += o.lost_stopped;
    lost_overflow += o.lost_overflow;
    lost_oversize += o.lost_oversize;
    duplicated += o.duplicated;
    reordered += o.reordered;
    corrupted_bit_flip += o.corrupted_bit_flip;
    corrupted_truncate += o.corrupted_truncate;
    corrupted_extend += o.corrupted_extend;
    restarts += o.restarts;
    clock_steps += o.clock_steps;
    return *this;
  }
};

class FaultStage {
 public:
  explicit FaultStage(const FaultConfig& config);
  ~FaultStage();
  FaultStage(const FaultStage&) = delete;
  FaultStage& operator=(const FaultStage&) = delete;

  // Publisher side: offers one sample published at now_ns (sender clock). Returns the number
  // of copies queued (0 when the sample was lost).
  int push(std::span<const uint8_t> bytes, int64_t now_ns) noexcept;

  // Subscriber side: hands every copy due by now_ns to on_sample(bytes, publish_ns) or
  // on_sample(bytes, publish_ns, const FaultMark&), in delivery-time order. Returns the count.
  template <typename F>
  int pop(int64_t now_ns, F&& on_sample) {
    int n = 0;
    while (heap_size_ > 0) {
      const Slot& s = slots_[heap_[0]];
      if (s.due_ns > now_ns) break;
      const uint16_t idx = heap_[0];
      heap_pop();
      const Slot& d = slots_[idx];
      const std::span<const uint8_t> bytes(d.bytes.data(), d.size);
      if constexpr (std::is_invocable_v<F&, std::span<const uint8_t>, int64_t, const FaultMark&>) {
        on_sample(bytes, d.publish_ns, d.mark);
      } else {
        on_sample(bytes, d.publish_ns);
      }
      free_[free_size_++] = idx;
      ++stats_.delivered;
      ++n;
    }
    return n;
  }

  // Earliest due time of a copy in flight (INT64_MAX when empty).
  [[nodiscard]] int64_t next_due_ns() const;
  [[nodiscard]] std::size_t pending() const { return heap_size_; }
  [[nodiscard]] const FaultStats& stats() const { return stats_; }
  [[nodiscard]] const FaultConfig& config() const { return cfg_; }
  // Drops everything in flight and restarts the schedule and the PRNG from the seed.
  void reset();

 private:
  struct Slot {
    int64_t due_ns = 0;
    uint64_t order = 0;  // tie-break: insertion order
    int64_t publish_ns = 0;
    uint32_t size = 0;
    FaultMark mark;
    std::array<uint8_t, kFaultMaxBytes> bytes{};
  };

  uint64_t next_u64() noexcept;
  double next_unit() noexcept;  // [0, 1)
  bool chance(double p) noexcept;
  int64_t uniform_ns(int64_t max_ns) noexcept;  // [0, max]
  // Slot index of the queued copy, −1 (counted as overflow) when the stage is full.
  int enqueue(std::span<const uint8_t> bytes, int64_t publish_ns, int64_t due_ns,
              const FaultMark& mark) noexcept;
  void corrupt(Slot& s) noexcept;
  bool less(uint16_t a, uint16_t b) const noexcept;
  void heap_push(uint16_t idx) noexcept;
  void heap_pop() noexcept;

  FaultConfig cfg_;
  FaultStats stats_;
  uint64_t rng_ = 0;
  bool started_ = false;
  int64_t t0_ns_ = 0;
  uint64_t order_ = 0;
  // Burst state.
  int64_t next_burst_ns_ = 0;
  uint32_t burst_left_ = 0;
  // Restart state.
  int64_t handled_restart_ = -1;  // index of the last restart occurrence applied
  bool have_seq_offset_ = false;
  uint32_t seq_offset_ = 0;
  // Clock step state.
  int64_t clock_steps_applied_ = 0;

  std::unique_ptr<Slot[]> slots_;
  std::unique_ptr<uint16_t[]> heap_;
  std::unique_ptr<uint16_t[]> free_;
  std::size_t heap_size_ = 0;
  std::size_t free_size_ = 0;
};

}  // namespace openmaster::link
