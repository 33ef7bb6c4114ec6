#include "link/source_gate.hpp"

namespace openmaster::link {

const char* source_verdict_name(SourceVerdict v) {
  switch (v) {
    case SourceVerdict::kAccept:
      return "accept";
    case SourceVerdict::kBound:
      return "bound";
    case SourceVerdict::kRebound:
      return "rebound";
    case SourceVerdict::kClosed:
      return "closed";
    case SourceVerdict::kOtherWriter:
      return "other writer";
    case SourceVerdict::kNotAllowed:
      return "not allowed";
  }
  return "unknown";
}

void SourceGate::open() noexcept {
  if (open_) return;
  open_ = true;
  bound_ = false;
  bound_src_ = {};
  other_last_ns_ = INT64_MIN;
}

void SourceGate::close() noexcept {
  open_ = false;
  bound_ = false;
  bound_src_ = {};
  other_last_ns_ = INT64_MIN;
}

WriterCount* SourceGate::count_of(const SampleSource& s) noexcept {
  for (std::size_t i = 0; i < n_counts_; ++i) {
    if (counts_[i].writer == s.writer) return &counts_[i];
  }
  if (n_counts_ == counts_.size()) return nullptr;
  WriterCount& c = counts_[n_counts_++];
  c.writer = s.writer;
  c.identity = s.identity;
  c.allowed = s.allowed;
  return &c;
}

SourceVerdict SourceGate::admit(const SampleSource& s, int64_t now_ns, bool bindable) noexcept {
  WriterCount* c = count_of(s);
  if (c == nullptr) ++overflow_;
  SourceVerdict v = SourceVerdict::kAccept;
  if (!open_) {
    v = SourceVerdict::kClosed;
  } else if (!bound_) {
    if (!s.allowed) {
      v = SourceVerdict::kNotAllowed;
    } else if (bindable) {
      bound_ = true;
      bound_src_ = s;
      ++binds_;
      v = SourceVerdict::kBound;
    }  // else: a malformed sample before any binding passes (the consumer faults on it)
  } else if (s.writer != bound_src_.writer) {
    const bool same_console = s.identity != 0 && s.identity == bound_src_.identity;
    if (same_console && s.allowed && bindable &&
        now_ns - bound_last_ns_ >= cfg_.rebind_silence_ns) {
      bound_src_ = s;
      ++rebinds_;
      v = SourceVerdict::kRebound;
    } else {
      v = s.allowed ? SourceVerdict::kOtherWriter : SourceVerdict::kNotAllowed;
    }
  }
  if (rejected(v)) {
    ++rejected_;
    if (bound_) other_last_ns_ = now_ns;
    if (c != nullptr) ++c->rejected;
  } else {
    if (bound_ && s.writer == bound_src_.writer) bound_last_ns_ = now_ns;
    if (c != nullptr) ++c->accepted;
  }
  if (c != nullptr) c->last_ns = now_ns;
  return v;
}

bool SourceGate::second_source(int64_t now_ns) const noexcept {
  return bound_ && other_last_ns_ != INT64_MIN && now_ns - other_last_ns_ < cfg_.presence_window_ns;
}

}  // namespace openmaster::link
