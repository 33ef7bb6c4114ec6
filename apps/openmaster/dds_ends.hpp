#pragma once
// The two ends of the DDS link as the `console` and `follower` commands set them up (transport
// set-up only: the sides themselves are session::ConsoleSession and session::FollowerSide).
//
// ConsoleDdsLink: per hand a MasterState publisher, its CRTK view (the session's MasterStateSink)
// and a FollowerState subscriber (received on CycloneDDS's thread, counted, recorded on lane 1).
// FollowerDdsLink: per hand a MasterState subscriber that offers each sample to the follower
// side with the writer it came from (the side binds each hand to one writer, link::SourceGate),
// and a FollowerState publisher fed by a thread of its own from the side's ring.
// Both ends print each new writer of a hand once (GUID, announced identity), and the console
// takes FollowerState from one follower writer per hand (the first; another writer's samples are
// rejected and counted; a restarted follower of the same identity is taken once the bound one
// has been silent for 0.5 s).

#include <array>
#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "link/dds_transport.hpp"
#include "session/console_session.hpp"
#include "session/follower_side.hpp"
#include "session/session_recorder.hpp"

namespace openmaster::app {

// Prints a writer of `topic` the first time one of its samples arrives (CycloneDDS's thread).
class NewWriterLog {
 public:
  // True (and printed, prefixed by `who`) when `writer` was not seen before.
  bool note(const char* who, const std::string& topic, const link::WriterInfo& info);

 private:
  std::mutex m_;
  std::array<uint64_t, 16> seen_{};
  std::size_t n_ = 0;
};

// Destroys a subscriber whose listener reads it through `p`, with `p` still pointing at it until
// its destructor (dds_delete, which waits for a listener in flight) has returned.
template <class T>
void destroy_listened(std::unique_ptr<T>& p) noexcept {
  if (!p) return;
  std::default_delete<T>()(p.get());
  (void)p.release();
}

struct ConsoleDdsLink final : session::MasterStateSink {
  std::unique_ptr<link::DdsParticipant> participant;
  std::array<NewWriterLog, 2> new_writers;
  std::array<std::unique_ptr<link::MasterStatePublisher>, 2> master;
  std::array<std::unique_ptr<link::CrtkViewPublisher>, 2> view;
  std::array<std::unique_ptr<link::FollowerStateSubscriber>, 2> follower;
  // follower[a] as its own listener sees it: published once built (a sample may arrive before
  // the unique_ptr is assigned), and still valid while the destructor's dds_delete waits for a
  // listener in flight (unique_ptr::reset() nulls the pointer before the destructor runs).
  std::array<std::atomic<link::FollowerStateSubscriber*>, 2> follower_self{};
  std::array<std::atomic<int64_t>, 2> follower_last_rx_ns{};
  std::array<std::atomic<int64_t>, 2> follower_max_gap_ns{};
  std::array<std::atomic<uint64_t>, 2> follower_received{};
  std::array<std::atomic<uint8_t>, 2> follower_state{};
  std::atomic<uint64_t> write_failures{0};
  // FollowerState source per hand (used on CycloneDDS's thread; read under the mutex).
  std::array<link::SourceGate, 2> follower_gate{};
  mutable std::array<std::mutex, 2> gate_mutex;
  // "<identity> (writer <guid>)" of the follower each hand listens to ("" while none).
  [[nodiscard]] std::string listening_to(int hand) const;
  std::mutex record_mutex;  // both hands' callbacks may run on different DDS threads: one lane

  void publish(int hand, const link::MasterState& ms) noexcept override {
    const auto a = static_cast<std::size_t>(hand);
    const bool ok = master[a]->publish(ms) && view[a]->publish(ms, link::ros_time_now_ns());
    if (!ok) write_failures.fetch_add(1, std::memory_order_relaxed);
  }
  void operating_state(link::CrtkState state) {
    for (auto& v : view)
      (void)v->publish_operating_state(state, true, false, link::ros_time_now_ns());
  }
  ~ConsoleDdsLink() override {
    // Destroyed in place, follower[a] still pointing at it: no callback after this.
    for (auto& f : follower) destroy_listened(f);
  }
};

// Opens the DDS end (throws with CycloneDDS's reason); returns nullptr when no follower matched
// within wait_s (> 0).
std::unique_ptr<ConsoleDdsLink> open_console_dds(const link::DdsConfig& cfg,
                                                 session::SessionRecorder* rec, double wait_s);

class FollowerDdsLink {
 public:
  // allow_consoles: identities whose master states may drive the arms (empty: any).
  FollowerDdsLink(const link::DdsConfig& cfg, session::FollowerSide& side,
                  const std::vector<std::string>& allow_consoles = {});
  ~FollowerDdsLink() { stop(); }
  FollowerDdsLink(const FollowerDdsLink&) = delete;
  FollowerDdsLink& operator=(const FollowerDdsLink&) = delete;

  // Subscribers first (no handler runs after this), then the publisher thread. Idempotent.
  void stop() noexcept;
  [[nodiscard]] uint64_t publish_failures() const noexcept { return failures_.load(); }
  // Writer details of a hand's master-state writers (after stop() too).
  [[nodiscard]] link::WriterInfo writer(int hand, uint64_t handle) const;
  [[nodiscard]] const std::vector<std::string>& allow_consoles() const { return allow_names_; }

 private:
  void publish_loop();
  [[nodiscard]] link::SampleSource source_of(const link::ReceiveInfo& info) const noexcept;
  [[nodiscard]] link::SampleSource source_of(uint64_t writer, uint64_t identity) const noexcept;
  link::DdsParticipant participant_;
  session::FollowerSide& side_;
  std::array<std::unique_ptr<link::MasterStateSubscriber>, 2> subs_;
  std::array<std::atomic<link::MasterStateSubscriber*>, 2> subs_self_{};  // as follower_self
  std::array<std::unique_ptr<link::FollowerStatePublisher>, 2> pubs_;
  std::vector<std::string> allow_names_;
  std::vector<uint64_t> allow_;  // identity hashes (read-only after construction)
  std::array<NewWriterLog, 2> new_writers_;
  std::array<std::vector<link::WriterInfo>, 2> writers_at_stop_;
  std::atomic<bool> stop_{false};
  std::atomic<uint64_t> failures_{0};
  std::thread publisher_;
};

}  // namespace openmaster::app
