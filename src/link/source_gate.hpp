#pragma once
// One source per stream: which writer a receiver takes its samples from (issue 18 item 6).
//
// Over DDS any participant of the domain may write on a hand's topic. A receiver that took every
// writer's samples would follow whichever writes the newest sequence numbers. The SourceGate binds
// the stream to ONE writer and rejects the samples of every other writer before they reach the
// consumer (the follower's adapter; the console's display):
//
//   closed (adapter disabled)  --open()-->  open, unbound
//   open, unbound              --sample of an allowed writer-->  bound to that writer (kBound)
//   bound to W                 --sample of W-->  kAccept
//   bound to W                 --sample of any other writer-->  rejected, counted per writer; a
//                                second source is then present for presence_window_ns
//   bound to W                 --sample of W' with W's identity, W silent for rebind_silence_ns,
//                                W' allowed-->  bound to W' (kRebound: the same console restarted)
//   any                        --close()-->  closed, unbound (the next open() binds anew)
// So the bound source changes only through close() → open() (the adapter's disable → enable),
// or when the bound writer has gone silent and a writer carrying the same identity takes over
// (a restarted console: its DDS writer is new, its identity is not). A writer of another
// identity never takes over a bound stream, whatever its sequence numbers.
//
// Writers are told apart by their DDS publication handle (unique per matched writer; its GUID
// and USER_DATA are looked up off the control path by the transport); the identity is a hash of
// the name the writer's USER_DATA carries ("openmaster.console=NAME;"), 0 when it has none.
// `allowed` is the receiver's allow-list verdict for that identity. Fixed storage, no allocation,
// not thread-safe (one consumer thread).

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

namespace openmaster::link {

// Who wrote a sample.
struct SampleSource {
  uint64_t writer = 0;    // DDS publication handle (0: unknown)
  uint64_t identity = 0;  // identity_hash() of the writer's identity (0: none)
  bool allowed = true;    // identity on the receiver's allow-list (or no allow-list)
};

// FNV-1a 64-bit of `name`; 0 for an empty name (no identity).
[[nodiscard]] constexpr uint64_t identity_hash(std::string_view name) noexcept {
  if (name.empty()) return 0;
  uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : name) {
    h ^= static_cast<uint8_t>(c);
    h *= 0x100000001b3ULL;
  }
  return h == 0 ? 1 : h;
}

enum class SourceVerdict : uint8_t {
  kAccept = 0,   // from the bound writer
  kBound,        // first sample after open(): this writer is now bound (accepted)
  kRebound,      // the bound writer was silent; a writer of the same identity took over
  kClosed,       // gate closed (consumer disabled): not bound, passed on as before binding
  kOtherWriter,  // rejected: another writer than the bound one
  kNotAllowed,   // rejected: identity not on the allow-list (never bound)
};
[[nodiscard]] constexpr bool rejected(SourceVerdict v) noexcept {
  return v == SourceVerdict::kOtherWriter || v == SourceVerdict::kNotAllowed;
}
const char* source_verdict_name(SourceVerdict v);

// Per-writer counts.
struct WriterCount {
  uint64_t writer = 0;
  uint64_t identity = 0;
  bool allowed = true;
  uint64_t accepted = 0;  // samples passed on (bound, or gate closed)
  uint64_t rejected = 0;  // samples rejected (another writer than the bound one, not allowed)
  int64_t last_ns = 0;    // last sample, ns
};

struct SourceGateConfig {
  // A rejected writer counts as present for this long after its last sample, ns.
  int64_t presence_window_ns = 500'000'000;
  // The bound writer must have been silent this long before a writer of its identity may take
  // over, ns.
  int64_t rebind_silence_ns = 500'000'000;
};

class SourceGate {
 public:
  static constexpr std::size_t kMaxWriters = 8;  // writers counted one by one; more: overflow

  SourceGate() noexcept = default;
  explicit SourceGate(const SourceGateConfig& config) noexcept : cfg_(config) {}

  void open() noexcept;   // consumer enabled: the next allowed writer is bound
  void close() noexcept;  // consumer disabled: unbound; samples pass as kClosed
  [[nodiscard]] bool is_open() const noexcept { return open_; }

  // Decides on one sample at now. `bindable`: the sample may bind an unbound gate (false for
  // malformed samples, which never bind). Counts per writer.
  SourceVerdict admit(const SampleSource& source, int64_t now_ns, bool bindable = true) noexcept;

  // A writer other than the bound one sent a sample within presence_window_ns before now.
  [[nodiscard]] bool second_source(int64_t now_ns) const noexcept;

  [[nodiscard]] bool bound() const noexcept { return bound_; }
  [[nodiscard]] const SampleSource& bound_source() const noexcept { return bound_src_; }
  [[nodiscard]] std::span<const WriterCount> writers() const noexcept {
    return {counts_.data(), n_counts_};
  }
  [[nodiscard]] uint64_t rejected_total() const noexcept { return rejected_; }
  [[nodiscard]] uint64_t writers_overflow() const noexcept { return overflow_; }
  [[nodiscard]] uint32_t binds() const noexcept { return binds_; }
  [[nodiscard]] uint32_t rebinds() const noexcept { return rebinds_; }

 private:
  WriterCount* count_of(const SampleSource& s) noexcept;

  SourceGateConfig cfg_;
  bool open_ = false;
  bool bound_ = false;
  SampleSource bound_src_;
  int64_t bound_last_ns_ = 0;
  int64_t other_last_ns_ = INT64_MIN;
  std::array<WriterCount, kMaxWriters> counts_{};
  std::size_t n_counts_ = 0;
  uint64_t rejected_ = 0;
  uint64_t overflow_ = 0;
  uint32_t binds_ = 0;
  uint32_t rebinds_ = 0;
};

}  // namespace openmaster::link
