#include "openmaster/dds_ends.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>

namespace openmaster::app {

bool NewWriterLog::note(const char* who, const std::string& topic, const link::WriterInfo& info) {
  {
    const std::lock_guard lock(m_);
    for (std::size_t i = 0; i < n_; ++i) {
      if (seen_[i] == info.handle) return false;
    }
    if (n_ == seen_.size()) return false;
    seen_[n_++] = info.handle;
  }
  fmt::print("{}: {}: writer {:x} (guid {}, identity '{}', user data '{}')\n", who, topic,
             info.handle, info.guid.empty() ? "?" : info.guid, info.identity, info.user_data);
  std::fflush(stdout);
  return true;
}

std::string ConsoleDdsLink::listening_to(int hand) const {
  const auto a = static_cast<std::size_t>(hand);
  uint64_t handle = 0;
  {
    const std::lock_guard lock(gate_mutex[a]);
    if (!follower_gate[a].bound()) return "";
    handle = follower_gate[a].bound_source().writer;
  }
  const link::WriterInfo w = follower[a]->writer(handle);
  return fmt::format("'{}' (writer {:x}, guid {})", w.identity, handle, w.guid);
}

std::unique_ptr<ConsoleDdsLink> open_console_dds(const link::DdsConfig& cfg,
                                                 session::SessionRecorder* rec, double wait_s) {
  auto dds = std::make_unique<ConsoleDdsLink>();
  dds->participant = std::make_unique<link::DdsParticipant>(cfg);
  for (auto& g : dds->follower_gate) g.open();
  for (std::size_t a = 0; a < 2; ++a) {
    const link::Side side = a == 0 ? link::Side::kRight : link::Side::kLeft;
    dds->master[a] = std::make_unique<link::MasterStatePublisher>(*dds->participant, side);
    dds->view[a] = std::make_unique<link::CrtkViewPublisher>(*dds->participant, side);
    ConsoleDdsLink* d = dds.get();
    dds->follower[a] = std::make_unique<link::FollowerStateSubscriber>(
        *dds->participant, side,
        [d, rec, a, side](const link::FollowerState& fs, const link::ReceiveInfo& info) {
          link::FollowerStateSubscriber* self = nullptr;
          while ((self = d->follower_self[a].load(std::memory_order_acquire)) == nullptr) {
            std::this_thread::yield();  // a sample before open_console_dds published it
          }
          const link::WriterInfo w = self->writer(info.writer);
          d->new_writers[a].note("console", self->topic(), w);
          link::SourceVerdict v = link::SourceVerdict::kAccept;
          {
            const std::lock_guard lock(d->gate_mutex[a]);
            v = d->follower_gate[a].admit({info.writer, info.identity, true}, info.receive_ns);
          }
          if (link::rejected(v)) return;  // another follower's writer: counted, not shown
          if (v == link::SourceVerdict::kBound || v == link::SourceVerdict::kRebound) {
            fmt::print("console: {} listens to follower '{}' (writer {:x}, guid {}){}\n",
                       link::side_name(side), w.identity, info.writer, w.guid,
                       v == link::SourceVerdict::kRebound ? ", the same follower restarted" : "");
            std::fflush(stdout);
          }
          const int64_t last = d->follower_last_rx_ns[a].exchange(info.receive_ns);
          if (last > 0 && info.receive_ns - last > d->follower_max_gap_ns[a].load()) {
            d->follower_max_gap_ns[a].store(info.receive_ns - last);
          }
          d->follower_received[a].fetch_add(1);
          d->follower_state[a].store(static_cast<uint8_t>(fs.state));
          if (rec != nullptr) {
            const std::lock_guard lock(d->record_mutex);
            rec->push(rec->lane(1), rec->channels(static_cast<int>(a)).follower_state, fs.seq,
                      info.receive_ns, info.receive_ns, fs);
          }
        },
        [side](const link::SampleDrop& drop) {
          fmt::print(stderr, "console: {} follower_state dropped: {} ({})\n", link::side_name(side),
                     link::drop_reason_name(drop.reason), drop.field);
        });
    dds->follower_self[a].store(dds->follower[a].get(), std::memory_order_release);
  }
  fmt::print("  dds: domain {}, {} and {} (+ CRTK view), interface {}, console identity '{}'\n",
             dds->participant->domain_id(), dds->master[0]->topic(), dds->master[1]->topic(),
             cfg.network_interface.empty() ? "(any)" : cfg.network_interface,
             link::dds_identity(cfg));
  if (wait_s > 0.0) {
    const auto timeout = static_cast<int64_t>(wait_s * 1e9);
    if (!dds->master[0]->wait_for_subscribers(1, timeout) ||
        !dds->master[1]->wait_for_subscribers(1, timeout)) {
      return nullptr;
    }
    // Matching our writers does not yet mean the readers know them: let discovery settle.
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    fmt::print("  dds: follower matched on both hands\n");
  }
  dds->operating_state(link::CrtkState::kEnabled);
  std::fflush(stdout);
  return dds;
}

link::SampleSource FollowerDdsLink::source_of(uint64_t writer, uint64_t identity) const noexcept {
  link::SampleSource src{writer, identity, true};
  if (!allow_.empty()) {
    src.allowed = std::find(allow_.begin(), allow_.end(), identity) != allow_.end();
  }
  return src;
}

link::SampleSource FollowerDdsLink::source_of(const link::ReceiveInfo& info) const noexcept {
  return source_of(info.writer, info.identity);
}

link::WriterInfo FollowerDdsLink::writer(int hand, uint64_t handle) const {
  const auto a = static_cast<std::size_t>(hand);
  if (subs_[a]) return subs_[a]->writer(handle);
  for (const auto& w : writers_at_stop_[a]) {
    if (w.handle == handle) return w;
  }
  return {};
}

FollowerDdsLink::FollowerDdsLink(const link::DdsConfig& cfg, session::FollowerSide& side,
                                 const std::vector<std::string>& allow_consoles)
    : participant_(cfg), side_(side), allow_names_(allow_consoles) {
  for (const auto& name : allow_consoles) allow_.push_back(link::identity_hash(name));
  for (std::size_t a = 0; a < 2; ++a) {
    const link::Side s = a == 0 ? link::Side::kRight : link::Side::kLeft;
    const int h = static_cast<int>(a);
    subs_[a] = std::make_unique<link::MasterStateSubscriber>(
        participant_, s,
        [this, h, a](const link::MasterState& st, const link::ReceiveInfo& info) {
          link::MasterStateSubscriber* self = nullptr;
          while ((self = subs_self_[a].load(std::memory_order_acquire)) == nullptr) {
            std::this_thread::yield();  // a sample before the constructor published it
          }
          new_writers_[a].note("follower", self->topic(), self->writer(info.writer));
          // Same host: the writer's wall-clock source timestamp maps onto our monotonic clock.
          const int64_t latency =
              link::ros_time_from_steady_ns(info.receive_ns) - info.source_timestamp_ns;
          side_.offer(h, st, info.receive_ns, info.receive_ns - std::max<int64_t>(0, latency),
                      source_of(info));
        },
        [this, h, s](const link::SampleDrop& drop) {
          side_.offer_malformed(h, drop.receive_ns, source_of(drop.writer, drop.identity));
          fmt::print(stderr, "follower: {} master_state dropped: {} (field '{}', {} bytes)\n",
                     link::side_name(s), link::drop_reason_name(drop.reason), drop.field,
                     drop.body_bytes);
        });
    subs_self_[a].store(subs_[a].get(), std::memory_order_release);
    pubs_[a] = std::make_unique<link::FollowerStatePublisher>(participant_, s);
  }
  fmt::print("  dds: domain {}, {} and {}; publishing {} and {}; follower identity '{}'\n",
             participant_.domain_id(), subs_[0]->topic(), subs_[1]->topic(), pubs_[0]->topic(),
             pubs_[1]->topic(), link::dds_identity(cfg));
  if (!allow_names_.empty()) {
    std::string names;
    for (const auto& n : allow_names_) names += (names.empty() ? "'" : ", '") + n + "'";
    fmt::print("  dds: master states accepted only from console {}\n", names);
  }
  publisher_ = std::thread([this] { publish_loop(); });
}

void FollowerDdsLink::stop() noexcept {
  for (std::size_t a = 0; a < 2; ++a) {
    if (!subs_[a]) continue;
    try {
      writers_at_stop_[a] = subs_[a]->writers();
    } catch (...) {  // out of memory: the summary then lacks the writers' names
    }
    destroy_listened(subs_[a]);  // subs_self_[a] valid until its listener is done
  }
  stop_.store(true);
  if (publisher_.joinable()) publisher_.join();
}

void FollowerDdsLink::publish_loop() {
  session::OutgoingState st;
  while (!stop_.load(std::memory_order_relaxed)) {
    bool any = false;
    while (side_.poll_state(st)) {
      any = true;
      if (!pubs_[static_cast<std::size_t>(st.hand)]->publish(st.state)) failures_.fetch_add(1);
    }
    if (!any) std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
}

}  // namespace openmaster::app
