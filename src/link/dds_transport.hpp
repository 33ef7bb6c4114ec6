#pragma once
// DDS transport of the link (CycloneDDS C API underneath, hidden behind pimpl: no DDS type in
// this header). Topics and types follow ROS 2's naming, so a ROS 2 node subscribes without a
// bridge (msg/README.md):
//   rt/<namespace>/<side>/master_state    openmaster_msgs::msg::dds_::MasterState_   (96-byte body)
//   rt/<namespace>/<side>/follower_state  openmaster_msgs::msg::dds_::FollowerState_ (104 bytes)
//   rt/<namespace>/<side>/measured_cp, measured_js, gripper/measured_js, clutch, operating_state
//                                          (CRTK-style view, standard ROS 2 types)
// QoS on every endpoint: reliable, volatile, keep-last `history_depth`, XCDR1 (ROS 2 default).
//
// Every participant is confined by the generated CycloneDDS configuration (dds_config_xml):
// by default interface lo, multicast off, unicast peer localhost. Domain: DdsConfig::domain_id,
// else ROS_DOMAIN_ID, else 0.
//
// Reception is event-driven: a CycloneDDS listener calls the handler on CycloneDDS's receive
// thread for each sample, right after the sample arrives. The handler must be short and must not
// block (hand the sample over through a lock-free slot or ring); it is never called after the
// subscriber's destructor returns. Malformed samples never reach the handler: they are counted
// by reason (SubscriberStats) and reported to the optional drop handler.

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "link/codec.hpp"
#include "link/messages.hpp"
#include "link/source_gate.hpp"

namespace openmaster::link {

// DDS Security (OMG DDS Security 1.1 builtin plugins: PKI-DH authentication, permissions access
// control, AES-GCM crypto), as shipped with Debian's CycloneDDS 0.10.2 under
// /usr/lib/x86_64-linux-gnu/libddsc0debian/. Every file is a local path (PEM certificates and
// key; governance and permissions as S/MIME documents signed by the permissions CA). With
// `enabled`, every participant of the domain authenticates, and only peers with a certificate
// from identity_ca and permissions from permissions_ca are admitted; what the governance
// protects (discovery, liveliness, data) is encrypted/signed on the wire.
struct DdsSecurityConfig {
  bool enabled = false;
  std::string identity_ca;           // identity CA certificate (PEM)
  std::string identity_certificate;  // this participant's certificate, signed by identity_ca
  std::string private_key;           // its private key (PEM, unencrypted)
  std::string permissions_ca;        // permissions CA certificate (PEM)
  std::string governance;            // signed governance document (.p7s)
  std::string permissions;           // signed permissions document (.p7s)
  std::string plugin_dir = "/usr/lib/x86_64-linux-gnu/libddsc0debian";  // libdds_security_*.so

  template <class V>
  void visit(V& v) {
    v("enabled", enabled);
    v("identity_ca", identity_ca);
    v("identity_certificate", identity_certificate);
    v("private_key", private_key);
    v("permissions_ca", permissions_ca);
    v("governance", governance);
    v("permissions", permissions);
    v("plugin_dir", plugin_dir);
  }
};

struct DdsConfig {
  // DDS domain; -1: take ROS_DOMAIN_ID from the environment, 0 when it is unset. Range 0..232.
  int domain_id = -1;
  // Network interface name CycloneDDS binds to. "lo" keeps all traffic on this machine; a real
  // two-machine deployment names its dedicated interface.
  std::string network_interface = "lo";
  // Unicast discovery peers (host names or addresses).
  std::vector<std::string> peers{"localhost"};
  // Multicast discovery and data; off by default (loopback is not multicast-capable).
  bool allow_multicast = false;
  // Highest participant index tried on this host (participant index "auto"); bounds how many
  // participants of one domain can run on one machine.
  int max_auto_participant_index = 32;
  // DDS partition of every writer and reader; "" is the default partition (what ROS 2 nodes
  // use). Endpoints in different partitions never match, even on the same domain and topic.
  std::string partition;
  // ROS namespace of every topic: rt/<topic_namespace>/<side>/...
  std::string topic_namespace = "openmaster";
  // KEEP_LAST depth of writers and readers (ROS 2 default profile: 10), samples.
  int history_depth = 10;
  // header.frame_id of the CRTK view (the console world frame W).
  std::string world_frame_id = "console_world";
  // SCHED_FIFO priority (1..99) of CycloneDDS's receive, delivery and timed-event threads;
  // 0 keeps them in the normal time-sharing class. On a loaded machine a time-sharing receive
  // thread waits behind other work before it runs the event-driven handler: a real-time
  // deployment gives the link's threads a real-time priority (needs CAP_SYS_NICE or an rtprio
  // limit; otherwise CycloneDDS reports the failure when the participant is created).
  int realtime_priority = 0;
  // Raw XML appended inside <Domain> of the generated configuration (expert overrides).
  std::string extra_xml;
  // DDS Security (off by default).
  DdsSecurityConfig security;
  // This end's name, carried in the USER_DATA QoS of its MasterState writers
  // ("openmaster.console=<identity>;pid=<pid>;") and FollowerState writers
  // ("openmaster.follower=<identity>;pid=<pid>;"); receivers bind to one writer and may check the
  // name against an allow-list (link::SourceGate). "": this machine's host name. Not
  // authenticated unless DDS Security is on (then only permitted participants write at all).
  std::string identity;

  template <class V>
  void visit(V& v) {
    v("domain_id", domain_id);
    v("network_interface", network_interface);
    v("peers", peers);
    v("allow_multicast", allow_multicast);
    v("max_auto_participant_index", max_auto_participant_index);
    v("partition", partition);
    v("topic_namespace", topic_namespace);
    v("history_depth", history_depth);
    v("world_frame_id", world_frame_id);
    v("realtime_priority", realtime_priority);
    v("extra_xml", extra_xml);
    v("security", security);
    v("identity", identity);
  }
};

// The CycloneDDS XML configuration a participant is created with (the same text could be given
// through CYCLONEDDS_URI). Throws std::invalid_argument on values that cannot go into XML, and,
// with security enabled, naming the first security file (or plugin) that is missing or
// unreadable — checked before anything is created.
[[nodiscard]] std::string dds_config_xml(const DdsConfig& config);

// Domain id of `config` after applying ROS_DOMAIN_ID; throws std::invalid_argument (naming the
// variable and the value) if it is not an integer in 0..232.
[[nodiscard]] int dds_resolve_domain_id(const DdsConfig& config);

// The identity this end announces: config.identity, else the host name. Throws
// std::invalid_argument if it contains ';' or '=' (the USER_DATA separators) or is longer than
// 64 bytes.
[[nodiscard]] std::string dds_identity(const DdsConfig& config);

// DDS topic name "rt/<namespace>/<side>/<leaf>".
[[nodiscard]] std::string dds_topic_name(const DdsConfig& config, Side side, std::string_view leaf);

// One DDS participant. Participants of one process and domain share one CycloneDDS domain
// instance, created with dds_config_xml(); creating a second participant on the same domain
// with a different configuration is an error. Throws std::runtime_error with the DDS reason.
class DdsParticipant {
 public:
  explicit DdsParticipant(const DdsConfig& config = {});
  ~DdsParticipant();
  DdsParticipant(const DdsParticipant&) = delete;
  DdsParticipant& operator=(const DdsParticipant&) = delete;

  [[nodiscard]] const DdsConfig& config() const;
  [[nodiscard]] int domain_id() const;

  struct Impl;
  [[nodiscard]] Impl& impl() { return *impl_; }

 private:
  std::unique_ptr<Impl> impl_;
};

// Why a received sample was dropped before reaching the handler.
enum class DropReason : uint8_t {
  kWrongSize = 0,   // body not the type's size (MasterState: 96 bytes)
  kEncapsulation,   // not plain little-endian CDR (XCDR1, identifier 0x0001)
  kUnknownVersion,  // version field is not the supported layout version
  kBadSide,         // side not 0 or 1
  kSideMismatch,    // side field differs from the side of the topic
  kBadClutch,       // clutch not 0 or 1
  kReservedFlags,   // reserved flag bits set
  kNonFinite,       // NaN or ±Inf
  kQuaternionNorm,  // orientation not a unit quaternion
  kGraspRange,      // grasp outside [0, 1]
  kBadEnum,         // FollowerState state/reason out of range
  kRange,           // FollowerState jaw outside [0, 1] or negative rcm deviation
  kCount
};
inline constexpr std::size_t kDropReasonCount = static_cast<std::size_t>(DropReason::kCount);
const char* drop_reason_name(DropReason r);

struct SampleDrop {
  DropReason reason = DropReason::kWrongSize;
  const char* field = "";      // offending field ("" if none)
  std::size_t body_bytes = 0;  // size of the CDR body as received, bytes
  int64_t receive_ns = 0;      // CLOCK_MONOTONIC at reception, ns
  uint64_t writer = 0;         // DDS publication handle of the writer
  uint64_t identity = 0;       // identity_hash() of the writer's announced identity (0: none)
};

// Arrival details passed to handlers.
struct ReceiveInfo {
  int64_t receive_ns = 0;           // CLOCK_MONOTONIC when the sample was taken, ns
  int64_t source_timestamp_ns = 0;  // DDS source timestamp set by the writer (wall clock), ns
  uint64_t writer = 0;              // DDS publication handle of the writer (never 0 over DDS)
  uint64_t identity = 0;            // identity_hash() of its announced identity (0: none)
};

// A writer a subscriber has received from: looked up once per writer on CycloneDDS's thread when
// its first sample arrives (dds_get_matched_publication_data), never on a control path.
struct WriterInfo {
  uint64_t handle = 0;         // DDS publication handle (ReceiveInfo::writer)
  std::string guid;            // writer GUID, 32 hex digits
  std::string identity;        // name after "openmaster.console=" / "openmaster.follower="
  uint64_t identity_hash = 0;  // identity_hash(identity)
  std::string user_data;       // the writer's USER_DATA as text
  bool resolved = false;       // the lookup succeeded
};

// Counters of a subscriber (read from any thread).
struct SubscriberStats {
  uint64_t received = 0;  // samples taken from DDS (valid data)
  uint64_t accepted = 0;  // handed to the handler
  uint64_t dropped = 0;   // sum of by_reason
  std::array<uint64_t, kDropReasonCount> by_reason{};
  [[nodiscard]] uint64_t count(DropReason r) const {
    return by_reason[static_cast<std::size_t>(r)];
  }
};

using MasterStateHandler = std::function<void(const MasterState&, const ReceiveInfo&)>;
using FollowerStateHandler = std::function<void(const FollowerState&, const ReceiveInfo&)>;
using DropHandler = std::function<void(const SampleDrop&)>;

// Publishes one hand's MasterState on rt/<ns>/<side>/master_state.
class MasterStatePublisher {
 public:
  MasterStatePublisher(DdsParticipant& participant, Side side);
  ~MasterStatePublisher();
  MasterStatePublisher(const MasterStatePublisher&) = delete;
  MasterStatePublisher& operator=(const MasterStatePublisher&) = delete;

  // Sends `state` as it is (the receiver validates). No allocation in OpenMaster code, but
  // CycloneDDS's dds_write itself mallocs (about 3 blocks per write in 0.10.2); returns false if
  // DDS refused the write. Never blocks longer than the reliable max-blocking time
  // (keep-last history does not block on slow readers).
  [[nodiscard]] bool publish(const MasterState& state) noexcept;
  // Sends 96 wire bytes (DESIGN.md §4) as they are, unchecked: the sample's XCDR1 body is these
  // bytes. For fault injection (link::FaultStage output, possibly corrupted). False if `wire` is
  // not 96 bytes or DDS refused the write.
  [[nodiscard]] bool publish_wire(std::span<const uint8_t> wire) noexcept;
  [[nodiscard]] int matched_subscribers() const;
  // Waits (setup time, polls every 5 ms) until at least `count` readers match.
  [[nodiscard]] bool wait_for_subscribers(int count, int64_t timeout_ns) const;
  [[nodiscard]] const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Receives one hand's MasterState; decodes every sample with link::decode() and checks that its
// side matches the topic. Valid samples go to `on_sample`, malformed ones to `on_drop`.
class MasterStateSubscriber {
 public:
  MasterStateSubscriber(DdsParticipant& participant, Side side, MasterStateHandler on_sample,
                        DropHandler on_drop = {});
  ~MasterStateSubscriber();
  MasterStateSubscriber(const MasterStateSubscriber&) = delete;
  MasterStateSubscriber& operator=(const MasterStateSubscriber&) = delete;

  [[nodiscard]] SubscriberStats stats() const;
  // Every writer a sample came from, in order of first sample (at most 16 are remembered).
  [[nodiscard]] std::vector<WriterInfo> writers() const;
  // The writer with this handle ({} with handle 0 if unknown).
  [[nodiscard]] WriterInfo writer(uint64_t handle) const;
  [[nodiscard]] int matched_publishers() const;
  [[nodiscard]] bool wait_for_publishers(int count, int64_t timeout_ns) const;
  [[nodiscard]] const std::string& topic() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Publishes one hand's FollowerState on rt/<ns>/<side>/follower_state.
class FollowerStatePublisher {
 public:
  FollowerStatePublisher(DdsParticipant& participant, Side side);
  ~FollowerStatePublisher();
  FollowerStatePublisher(const FollowerStatePublisher&) = delete;
  FollowerStatePublisher& operator=(const FollowerStatePublisher&) = delete;

  [[nodiscard]] bool publish(const FollowerState& state) noexcept;
  [[nodiscard]] int matched_subscribers() const;
  [[nodiscard]] bool wait_for_subscribers(int count, int64_t timeout_ns) const;
  [[nodiscard]] const std::string& topic() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Validation of a FollowerState by the rules its subscriber applies.
struct FollowerCheck {
  bool ok = true;
  DropReason reason = DropReason::kWrongSize;
  const char* field = "";
};
[[nodiscard]] FollowerCheck validate(const FollowerState& state) noexcept;

class FollowerStateSubscriber {
 public:
  FollowerStateSubscriber(DdsParticipant& participant, Side side, FollowerStateHandler on_sample,
                          DropHandler on_drop = {});
  ~FollowerStateSubscriber();
  FollowerStateSubscriber(const FollowerStateSubscriber&) = delete;
  FollowerStateSubscriber& operator=(const FollowerStateSubscriber&) = delete;

  [[nodiscard]] SubscriberStats stats() const;
  [[nodiscard]] std::vector<WriterInfo> writers() const;
  [[nodiscard]] WriterInfo writer(uint64_t handle) const;
  [[nodiscard]] int matched_publishers() const;
  [[nodiscard]] bool wait_for_publishers(int count, int64_t timeout_ns) const;
  [[nodiscard]] const std::string& topic() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// CRTK operating state (ecosystem.md §2.3).
enum class CrtkState : uint8_t { kDisabled, kEnabled, kPaused, kFault };
const char* crtk_state_name(CrtkState s);  // "DISABLED", "ENABLED", "PAUSED", "FAULT"

// CRTK-style view of one hand for ROS 2 / dVRK tools, under rt/<ns>/<side>/:
//   measured_cp          geometry_msgs/PoseStamped  X_WT (position m, quaternion), frame_id W
//   measured_js          sensor_msgs/JointState     names wrist_q7, wrist_q8; position rad
//   gripper/measured_js  sensor_msgs/JointState     name grasp; position 0 open … 1 closed
//   clutch               sensor_msgs/Joy            buttons[0] = 1 engaged, 0 released
//   operating_state      crtk_msgs/OperatingState
// Header stamps are ROS time (wall clock, ns since the epoch) given by the caller; a sample
// without the valid flag gets stamp 0 (CRTK: invalid data).
class CrtkViewPublisher {
 public:
  CrtkViewPublisher(DdsParticipant& participant, Side side);
  ~CrtkViewPublisher();
  CrtkViewPublisher(const CrtkViewPublisher&) = delete;
  CrtkViewPublisher& operator=(const CrtkViewPublisher&) = delete;

  // Publishes measured_cp, measured_js, gripper/measured_js and clutch. No allocation in
  // OpenMaster code. False if any write failed.
  [[nodiscard]] bool publish(const MasterState& state, int64_t ros_time_ns) noexcept;
  [[nodiscard]] bool publish_operating_state(CrtkState state, bool is_homed, bool is_busy,
                                             int64_t ros_time_ns) noexcept;
  // Readers matched on measured_cp.
  [[nodiscard]] int matched_subscribers() const;
  [[nodiscard]] bool wait_for_subscribers(int count, int64_t timeout_ns) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Wall clock (CLOCK_REALTIME), ns since the epoch: ROS time.
[[nodiscard]] int64_t ros_time_now_ns() noexcept;
// Converts a CLOCK_MONOTONIC stamp of this machine to ROS time (wall clock), ns.
[[nodiscard]] int64_t ros_time_from_steady_ns(int64_t steady_ns) noexcept;

}  // namespace openmaster::link
