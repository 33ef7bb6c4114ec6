#include "openmaster/dds_ends.hpp"

#include <fmt/core.h>

#include <chrono>

namespace openmaster::app {

std::unique_ptr<ConsoleDdsLink> open_console_dds(const link::DdsConfig& cfg,
                                                 session::SessionRecorder* rec, double wait_s) {
  auto dds = std::make_unique<ConsoleDdsLink>();
  dds->participant = std::make_unique<link::DdsParticipant>(cfg);
  for (std::size_t a = 0; a < 2; ++a) {
    const link::Side side = a == 0 ? link::Side::kRight : link::Side::kLeft;
    dds->master[a] = std::make_unique<link::MasterStatePublisher>(*dds->participant, side);
    dds->view[a] = std::make_unique<link::CrtkViewPublisher>(*dds->participant, side);
    ConsoleDdsLink* d = dds.get();
    dds->follower[a] = std::make_unique<link::FollowerStateSubscriber>(
        *dds->participant, side,
        [d, rec, a](const link::FollowerState& fs, const link::ReceiveInfo& info) {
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
  }
  fmt::print("  dds: domain {}, {} and {} (+ CRTK view), interface {}\n",
             dds->participant->domain_id(), dds->master[0]->topic(), dds->master[1]->topic(),
             cfg.network_interface.empty() ? "(any)" : cfg.network_interface);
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

FollowerDdsLink::FollowerDdsLink(const link::DdsConfig& cfg, session::FollowerSide& side)
    : participant_(cfg), side_(side) {
  for (std::size_t a = 0; a < 2; ++a) {
    const link::Side s = a == 0 ? link::Side::kRight : link::Side::kLeft;
    const int h = static_cast<int>(a);
    subs_[a] = std::make_unique<link::MasterStateSubscriber>(
        participant_, s,
        [this, h](const link::MasterState& st, const link::ReceiveInfo& info) {
          // Same host: the writer's wall-clock source timestamp maps onto our monotonic clock.
          const int64_t latency =
              link::ros_time_from_steady_ns(info.receive_ns) - info.source_timestamp_ns;
          side_.offer(h, st, info.receive_ns, info.receive_ns - std::max<int64_t>(0, latency));
        },
        [this, h, s](const link::SampleDrop& drop) {
          side_.offer_malformed(h, drop.receive_ns);
          fmt::print(stderr, "follower: {} master_state dropped: {} (field '{}', {} bytes)\n",
                     link::side_name(s), link::drop_reason_name(drop.reason), drop.field,
                     drop.body_bytes);
        });
    pubs_[a] = std::make_unique<link::FollowerStatePublisher>(participant_, s);
  }
  fmt::print("  dds: domain {}, {} and {}; publishing {} and {}\n", participant_.domain_id(),
             subs_[0]->topic(), subs_[1]->topic(), pubs_[0]->topic(), pubs_[1]->topic());
  publisher_ = std::thread([this] { publish_loop(); });
}

void FollowerDdsLink::stop() noexcept {
  for (auto& s : subs_) s.reset();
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
