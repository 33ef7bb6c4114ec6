#include "link/dds_transport.hpp"

#include <dds/dds.h>
#include <dds/ddsi/ddsi_serdata.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <utility>

#include <unistd.h>

#include "crtk_msgs/msg/OperatingState.h"
#include "geometry_msgs/msg/PoseStamped.h"
#include "openmaster_msgs/msg/FollowerState.h"
#include "openmaster_msgs/msg/MasterState.h"
#include "sensor_msgs/msg/JointState.h"
#include "sensor_msgs/msg/Joy.h"

namespace openmaster::link {

// The generated C struct is the wire layout itself (XCDR1 body = DESIGN.md §4).
static_assert(sizeof(openmaster_msgs_msg_dds__MasterState_) == kMasterStateWireSize);
static_assert(offsetof(openmaster_msgs_msg_dds__MasterState_, position) == 16);
static_assert(offsetof(openmaster_msgs_msg_dds__MasterState_, orientation) == 40);
static_assert(offsetof(openmaster_msgs_msg_dds__MasterState_, wrist) == 72);
static_assert(offsetof(openmaster_msgs_msg_dds__MasterState_, grasp) == 88);
static_assert(sizeof(openmaster_msgs_msg_dds__FollowerState_) == 104);

namespace {

constexpr int kMaxDomainId = 232;
// Largest serialized sample the MasterState reader copies out (header + body); anything larger
// is dropped as wrong size without copying.
constexpr std::size_t kMaxSampleBytes = 512;
constexpr std::size_t kCdrHeaderBytes = 4;

int64_t monotonic_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string dds_error(const char* what, dds_return_t rc) {
  return std::string("DDS: ") + what + " failed: " + dds_strretcode(rc < 0 ? rc : -rc);
}

void check_xml_text(const std::string& value, const char* key) {
  for (const char c : value) {
    if (c == '<' || c == '>' || c == '&' || c == '"' || c == '\'') {
      throw std::invalid_argument(std::string("DdsConfig.") + key + ": '" + value +
                                  "' contains a character not allowed in the DDS XML config");
    }
  }
}

// Process-wide CycloneDDS domains created by OpenMaster, shared by its participants.
struct DomainEntry {
  dds_entity_t domain = 0;
  std::string xml;
  int refs = 0;
};
std::mutex& domains_mutex() {
  static std::mutex m;
  return m;
}
std::map<int, DomainEntry>& domains() {
  static std::map<int, DomainEntry> d;
  return d;
}

void acquire_domain(int id, const std::string& xml) {
  std::lock_guard lock(domains_mutex());
  auto& all = domains();
  const auto it = all.find(id);
  if (it != all.end()) {
    if (it->second.xml != xml) {
      throw std::runtime_error("DDS: domain " + std::to_string(id) +
                               " already exists in this process with another configuration");
    }
    ++it->second.refs;
    return;
  }
  const dds_entity_t d = dds_create_domain(static_cast<dds_domainid_t>(id), xml.c_str());
  if (d < 0) {
    throw std::runtime_error(dds_error("dds_create_domain", d) + " (domain " + std::to_string(id) +
                             ", config " + xml + ")");
  }
  all[id] = DomainEntry{d, xml, 1};
}

void release_domain(int id) {
  std::lock_guard lock(domains_mutex());
  auto& all = domains();
  const auto it = all.find(id);
  if (it == all.end()) return;
  if (--it->second.refs == 0) {
    dds_delete(it->second.domain);
    all.erase(it);
  }
}

DropReason drop_reason_of(DecodeError e) {
  switch (e) {
    case DecodeError::kOk:
    case DecodeError::kWrongSize:
      return DropReason::kWrongSize;
    case DecodeError::kUnknownVersion:
      return DropReason::kUnknownVersion;
    case DecodeError::kBadSide:
      return DropReason::kBadSide;
    case DecodeError::kBadClutch:
      return DropReason::kBadClutch;
    case DecodeError::kReservedFlags:
      return DropReason::kReservedFlags;
    case DecodeError::kNonFinite:
      return DropReason::kNonFinite;
    case DecodeError::kQuaternionNorm:
      return DropReason::kQuaternionNorm;
    case DecodeError::kGraspRange:
      return DropReason::kGraspRange;
  }
  return DropReason::kWrongSize;
}

// RAII for a dds_qos_t with the ROS 2 default profile.
struct Qos {
  dds_qos_t* q;
  Qos(int depth, const std::string& partition) : Qos(depth) {
    if (!partition.empty()) dds_qset_partition1(q, partition.c_str());
  }
  explicit Qos(int depth) : q(dds_create_qos()) {
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, depth);
    const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(q, 1, &xcdr1);
  }
  ~Qos() { dds_delete_qos(q); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
};

bool wait_matched(const std::function<int()>& count_now, int count, int64_t timeout_ns) {
  const int64_t deadline = monotonic_now_ns() + timeout_ns;
  while (true) {
    if (count_now() >= count) return true;
    if (monotonic_now_ns() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

int publication_matched(dds_entity_t writer) {
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(writer, &st) < 0) return 0;
  return static_cast<int>(st.current_count);
}

int subscription_matched(dds_entity_t reader) {
  dds_subscription_matched_status_t st{};
  if (dds_get_subscription_matched_status(reader, &st) < 0) return 0;
  return static_cast<int>(st.current_count);
}

void fill_time(builtin_interfaces_msg_dds__Time_& t, int64_t ros_time_ns) {
  // ROS Time: sec = floor(t / 1e9), nanosec in [0, 1e9).
  int64_t sec = ros_time_ns / 1'000'000'000;
  int64_t nsec = ros_time_ns % 1'000'000'000;
  if (nsec < 0) {
    nsec += 1'000'000'000;
    sec -= 1;
  }
  t.sec = static_cast<int32_t>(sec);
  t.nanosec = static_cast<uint32_t>(nsec);
}

// Atomic counters behind SubscriberStats.
struct Counters {
  std::atomic<uint64_t> received{0};
  std::atomic<uint64_t> accepted{0};
  std::array<std::atomic<uint64_t>, kDropReasonCount> by_reason{};

  [[nodiscard]] SubscriberStats snapshot() const {
    SubscriberStats s;
    s.received = received.load(std::memory_order_relaxed);
    s.accepted = accepted.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < kDropReasonCount; ++i) {
      s.by_reason[i] = by_reason[i].load(std::memory_order_relaxed);
      s.dropped += s.by_reason[i];
    }
    return s;
  }
};

// The value of `key` in USER_DATA text "k1=v1;k2=v2;" ("" if absent).
std::string user_data_value(std::string_view text, std::string_view key) {
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find(';', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view item = text.substr(pos, end - pos);
    const std::size_t eq = item.find('=');
    if (eq != std::string_view::npos && item.substr(0, eq) == key) {
      return std::string(item.substr(eq + 1));
    }
    pos = end + 1;
  }
  return "";
}

// USER_DATA of this end's writers of one role ("console", "follower").
std::string announce(const DdsConfig& config, std::string_view role) {
  return "openmaster." + std::string(role) + "=" + dds_identity(config) +
         ";pid=" + std::to_string(getpid()) + ";";
}

// The writers a reader has received from, with the identity their USER_DATA announces. Looked
// up on CycloneDDS's thread at a writer's first sample (the lookup allocates; after it the
// handler only scans this fixed table). A failed lookup is retried at the writer's next samples,
// a few times.
class WriterTable {
 public:
  explicit WriterTable(std::string_view role_key) : key_(role_key) {}

  // Identity hash of `handle`'s writer (0: none announced, or not known yet).
  uint64_t identity(dds_entity_t reader, uint64_t handle) {
    const std::lock_guard lock(m_);
    for (std::size_t i = 0; i < n_; ++i) {
      Entry& e = entries_[i];
      if (e.info.handle != handle) continue;
      if (!e.info.resolved && e.tries < kMaxTries) resolve(reader, e);
      return e.info.identity_hash;
    }
    if (n_ == entries_.size()) return 0;
    Entry& e = entries_[n_++];
    e.info.handle = handle;
    resolve(reader, e);
    return e.info.identity_hash;
  }
  std::vector<WriterInfo> snapshot() const {
    const std::lock_guard lock(m_);
    std::vector<WriterInfo> out;
    for (std::size_t i = 0; i < n_; ++i) out.push_back(entries_[i].info);
    return out;
  }
  WriterInfo find(uint64_t handle) const {
    const std::lock_guard lock(m_);
    for (std::size_t i = 0; i < n_; ++i) {
      if (entries_[i].info.handle == handle) return entries_[i].info;
    }
    return {};
  }

 private:
  static constexpr int kMaxTries = 5;
  struct Entry {
    WriterInfo info;
    int tries = 0;
  };
  void resolve(dds_entity_t reader, Entry& e) {
    ++e.tries;
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, e.info.handle);
    if (ep == nullptr) return;
    static constexpr char kHex[] = "0123456789abcdef";
    e.info.guid.clear();
    for (const uint8_t b : ep->key.v) {
      e.info.guid += kHex[b >> 4];
      e.info.guid += kHex[b & 0xF];
    }
    void* ud = nullptr;
    std::size_t sz = 0;
    if (ep->qos != nullptr && dds_qget_userdata(ep->qos, &ud, &sz) && ud != nullptr) {
      e.info.user_data.assign(static_cast<const char*>(ud), sz);
      dds_free(ud);
    }
    e.info.identity = user_data_value(e.info.user_data, key_);
    e.info.identity_hash = identity_hash(e.info.identity);
    e.info.resolved = true;
    dds_builtintopic_free_endpoint(ep);
  }

  std::string key_;
  mutable std::mutex m_;
  std::array<Entry, 16> entries_{};
  std::size_t n_ = 0;
};

// A readable file, else std::invalid_argument naming the key and the path.
void check_file(const std::string& path, const char* key) {
  if (path.empty()) {
    throw std::invalid_argument(std::string("DdsConfig.security.") + key +
                                ": required when security is enabled");
  }
  check_xml_text(path, key);
  if (access(path.c_str(), R_OK) != 0) {
    throw std::invalid_argument(std::string("DdsConfig.security.") + key + ": '" + path +
                                "': " + std::strerror(errno));
  }
}

std::string security_xml(const DdsSecurityConfig& s) {
  check_file(s.identity_ca, "identity_ca");
  check_file(s.identity_certificate, "identity_certificate");
  check_file(s.private_key, "private_key");
  check_file(s.permissions_ca, "permissions_ca");
  check_file(s.governance, "governance");
  check_file(s.permissions, "permissions");
  const std::string auth = s.plugin_dir + "/libdds_security_auth.so";
  const std::string ac = s.plugin_dir + "/libdds_security_ac.so";
  const std::string crypto = s.plugin_dir + "/libdds_security_crypto.so";
  check_file(auth, "plugin_dir");
  check_file(ac, "plugin_dir");
  check_file(crypto, "plugin_dir");
  auto file = [](const std::string& p) { return "file:" + p; };
  std::string x = "<Security><Authentication>";
  x += "<Library path=\"" + auth +
       "\" initFunction=\"init_authentication\" finalizeFunction=\"finalize_authentication\"/>";
  x += "<IdentityCA>" + file(s.identity_ca) + "</IdentityCA>";
  x += "<IdentityCertificate>" + file(s.identity_certificate) + "</IdentityCertificate>";
  x += "<PrivateKey>" + file(s.private_key) + "</PrivateKey>";
  x += "</Authentication><AccessControl>";
  x += "<Library path=\"" + ac +
       "\" initFunction=\"init_access_control\" finalizeFunction=\"finalize_access_control\"/>";
  x += "<PermissionsCA>" + file(s.permissions_ca) + "</PermissionsCA>";
  x += "<Governance>" + file(s.governance) + "</Governance>";
  x += "<Permissions>" + file(s.permissions) + "</Permissions>";
  x += "</AccessControl><Cryptographic>";
  x += "<Library path=\"" + crypto +
       "\" initFunction=\"init_crypto\" finalizeFunction=\"finalize_crypto\"/>";
  x += "</Cryptographic></Security>";
  return x;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Configuration

std::string dds_config_xml(const DdsConfig& config) {
  check_xml_text(config.network_interface, "network_interface");
  for (const auto& p : config.peers) check_xml_text(p, "peers");
  if (config.max_auto_participant_index < 0 || config.max_auto_participant_index > 120) {
    throw std::invalid_argument("DdsConfig.max_auto_participant_index: expected 0..120, got " +
                                std::to_string(config.max_auto_participant_index));
  }
  std::string xml = "<CycloneDDS><Domain id=\"any\"><General>";
  if (!config.network_interface.empty()) {
    xml += "<Interfaces><NetworkInterface name=\"" + config.network_interface + "\"/></Interfaces>";
  }
  xml += std::string("<AllowMulticast>") + (config.allow_multicast ? "true" : "false") +
         "</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>";
  xml += "<MaxAutoParticipantIndex>" + std::to_string(config.max_auto_participant_index) +
         "</MaxAutoParticipantIndex>";
  if (!config.peers.empty()) {
    xml += "<Peers>";
    for (const auto& p : config.peers) xml += "<Peer address=\"" + p + "\"/>";
    xml += "</Peers>";
  }
  xml += "</Discovery>";
  if (config.realtime_priority < 0 || config.realtime_priority > 99) {
    throw std::invalid_argument("DdsConfig.realtime_priority: expected 0..99, got " +
                                std::to_string(config.realtime_priority));
  }
  if (config.realtime_priority > 0) {
    // One receive thread ("recv", which the Threads section can name) instead of the per-socket
    // recvUC/recvMC pair, so that the thread running the handlers gets the priority.
    xml += "<Internal><MultipleReceiveThreads>false</MultipleReceiveThreads></Internal><Threads>";
    for (const char* t : {"recv", "dq.user", "dq.builtins", "tev", "xmit.user"}) {
      xml += std::string("<Thread name=\"") + t +
             "\"><Scheduling><Class>realtime</Class><Priority>" +
             std::to_string(config.realtime_priority) + "</Priority></Scheduling></Thread>";
    }
    xml += "</Threads>";
  }
  if (config.security.enabled) xml += security_xml(config.security);
  xml += config.extra_xml + "</Domain></CycloneDDS>";
  return xml;
}

int dds_resolve_domain_id(const DdsConfig& config) {
  if (config.domain_id >= 0) {
    if (config.domain_id > kMaxDomainId) {
      throw std::invalid_argument("DdsConfig.domain_id: expected 0..232 or -1, got " +
                                  std::to_string(config.domain_id));
    }
    return config.domain_id;
  }
  if (config.domain_id != -1) {
    throw std::invalid_argument("DdsConfig.domain_id: expected 0..232 or -1, got " +
                                std::to_string(config.domain_id));
  }
  const char* env = std::getenv("ROS_DOMAIN_ID");
  if (env == nullptr || *env == '\0') return 0;
  char* end = nullptr;
  const long v = std::strtol(env, &end, 10);
  if (end == env || *end != '\0' || v < 0 || v > kMaxDomainId) {
    throw std::invalid_argument(std::string("ROS_DOMAIN_ID: expected an integer 0..232, got '") +
                                env + "'");
  }
  return static_cast<int>(v);
}

std::string dds_identity(const DdsConfig& config) {
  std::string id = config.identity;
  if (id.empty()) {
    std::array<char, 256> host{};
    if (gethostname(host.data(), host.size() - 1) == 0) id = host.data();
    if (id.empty()) id = "unknown-host";
  }
  if (id.size() > 64 || id.find_first_of(";=") != std::string::npos) {
    throw std::invalid_argument("DdsConfig.identity: '" + id +
                                "': expected at most 64 bytes without ';' or '='");
  }
  return id;
}

std::string dds_topic_name(const DdsConfig& config, Side side, std::string_view leaf) {
  std::string name = "rt/";
  if (!config.topic_namespace.empty()) name += config.topic_namespace + "/";
  name += side_name(side);
  name += "/";
  name += leaf;
  return name;
}

const char* drop_reason_name(DropReason r) {
  switch (r) {
    case DropReason::kWrongSize:
      return "wrong size";
    case DropReason::kEncapsulation:
      return "not little-endian XCDR1";
    case DropReason::kUnknownVersion:
      return "unknown version";
    case DropReason::kBadSide:
      return "bad side";
    case DropReason::kSideMismatch:
      return "side does not match topic";
    case DropReason::kBadClutch:
      return "bad clutch";
    case DropReason::kReservedFlags:
      return "reserved flags set";
    case DropReason::kNonFinite:
      return "non-finite value";
    case DropReason::kQuaternionNorm:
      return "quaternion not unit";
    case DropReason::kGraspRange:
      return "grasp out of range";
    case DropReason::kBadEnum:
      return "enum out of range";
    case DropReason::kRange:
      return "value out of range";
    case DropReason::kCount:
      break;
  }
  return "unknown";
}

const char* crtk_state_name(CrtkState s) {
  switch (s) {
    case CrtkState::kDisabled:
      return "DISABLED";
    case CrtkState::kEnabled:
      return "ENABLED";
    case CrtkState::kPaused:
      return "PAUSED";
    case CrtkState::kFault:
      return "FAULT";
  }
  return "FAULT";
}

int64_t ros_time_now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int64_t ros_time_from_steady_ns(int64_t steady_ns) noexcept {
  return ros_time_now_ns() - (monotonic_now_ns() - steady_ns);
}

// ---------------------------------------------------------------------------------------------
// Participant

struct DdsParticipant::Impl {
  DdsConfig config;
  int domain_id = 0;
  dds_entity_t participant = 0;

  // Creates (or finds) topic `name` of `desc` on this participant.
  dds_entity_t topic(const dds_topic_descriptor_t* desc, const std::string& name) const {
    const dds_entity_t t = dds_create_topic(participant, desc, name.c_str(), nullptr, nullptr);
    if (t < 0) throw std::runtime_error(dds_error("dds_create_topic", t) + " (topic " + name + ")");
    return t;
  }
  dds_entity_t writer(const dds_topic_descriptor_t* desc, const std::string& name,
                      const std::string& user_data = {}) const {
    const Qos qos(config.history_depth, config.partition);
    if (!user_data.empty()) dds_qset_userdata(qos.q, user_data.data(), user_data.size());
    const dds_entity_t w = dds_create_writer(participant, topic(desc, name), qos.q, nullptr);
    if (w < 0)
      throw std::runtime_error(dds_error("dds_create_writer", w) + " (topic " + name + ")");
    return w;
  }
  dds_entity_t reader(const dds_topic_descriptor_t* desc, const std::string& name,
                      const dds_listener_t* listener) const {
    const Qos qos(config.history_depth, config.partition);
    const dds_entity_t r = dds_create_reader(participant, topic(desc, name), qos.q, listener);
    if (r < 0)
      throw std::runtime_error(dds_error("dds_create_reader", r) + " (topic " + name + ")");
    return r;
  }
};

DdsParticipant::DdsParticipant(const DdsConfig& config) : impl_(std::make_unique<Impl>()) {
  if (config.history_depth < 1) {
    throw std::invalid_argument("DdsConfig.history_depth: expected >= 1, got " +
                                std::to_string(config.history_depth));
  }
  impl_->config = config;
  impl_->domain_id = dds_resolve_domain_id(config);
  acquire_domain(impl_->domain_id, dds_config_xml(config));
  impl_->participant =
      dds_create_participant(static_cast<dds_domainid_t>(impl_->domain_id), nullptr, nullptr);
  if (impl_->participant < 0) {
    const auto rc = impl_->participant;
    release_domain(impl_->domain_id);
    throw std::runtime_error(dds_error("dds_create_participant", rc) + " (domain " +
                             std::to_string(impl_->domain_id) + ")");
  }
}

DdsParticipant::~DdsParticipant() {
  dds_delete(impl_->participant);
  release_domain(impl_->domain_id);
}

const DdsConfig& DdsParticipant::config() const { return impl_->config; }
int DdsParticipant::domain_id() const { return impl_->domain_id; }

// ---------------------------------------------------------------------------------------------
// MasterState

struct MasterStatePublisher::Impl {
  std::string topic;
  dds_entity_t writer = 0;
};

MasterStatePublisher::MasterStatePublisher(DdsParticipant& participant, Side side)
    : impl_(std::make_unique<Impl>()) {
  impl_->topic = dds_topic_name(participant.config(), side, "master_state");
  impl_->writer =
      participant.impl().writer(&openmaster_msgs_msg_dds__MasterState__desc, impl_->topic,
                                announce(participant.config(), "console"));
}

MasterStatePublisher::~MasterStatePublisher() { dds_delete(impl_->writer); }

bool MasterStatePublisher::publish(const MasterState& s) noexcept {
  openmaster_msgs_msg_dds__MasterState_ m{};
  m.stamp_ns = s.stamp_ns;
  m.seq = s.seq;
  m.side = static_cast<uint8_t>(s.side);
  m.clutch = s.clutch;
  m.flags = s.flags;
  m.version = s.version;
  std::memcpy(m.position, s.position_W_m.data(), sizeof(m.position));
  std::memcpy(m.orientation, s.orientation_W_xyzw.data(), sizeof(m.orientation));
  std::memcpy(m.wrist, s.wrist_rad.data(), sizeof(m.wrist));
  m.grasp = s.grasp;
  return dds_write(impl_->writer, &m) == DDS_RETCODE_OK;
}

bool MasterStatePublisher::publish_wire(std::span<const uint8_t> wire) noexcept {
  if (wire.size() != kMasterStateWireSize) return false;
  openmaster_msgs_msg_dds__MasterState_ m{};
  std::memcpy(&m, wire.data(), sizeof(m));  // the C struct is the wire layout (static_asserts)
  return dds_write(impl_->writer, &m) == DDS_RETCODE_OK;
}

int MasterStatePublisher::matched_subscribers() const { return publication_matched(impl_->writer); }
bool MasterStatePublisher::wait_for_subscribers(int count, int64_t timeout_ns) const {
  return wait_matched([this] { return matched_subscribers(); }, count, timeout_ns);
}
const std::string& MasterStatePublisher::topic() const { return impl_->topic; }

struct MasterStateSubscriber::Impl {
  Side side = Side::kRight;
  std::string topic;
  MasterStateHandler on_sample;
  DropHandler on_drop;
  Counters counters;
  WriterTable writers{"openmaster.console"};
  dds_entity_t reader = 0;
  dds_entity_t cb_reader = 0;         // the reader as the listener was given it
  uint64_t writer = 0, identity = 0;  // of the sample being handled

  void drop(DropReason reason, const char* field, std::size_t body_bytes, int64_t now) {
    counters.by_reason[static_cast<std::size_t>(reason)].fetch_add(1, std::memory_order_relaxed);
    if (on_drop) on_drop(SampleDrop{reason, field, body_bytes, now, writer, identity});
  }

  // One serialized sample: 4-byte encapsulation header, then the XCDR1 body.
  void handle(const ddsi_serdata* sd, const dds_sample_info_t& si) {
    const int64_t now = monotonic_now_ns();
    counters.received.fetch_add(1, std::memory_order_relaxed);
    writer = si.publication_handle;
    identity = writers.identity(cb_reader, writer);
    const std::size_t size = ddsi_serdata_size(sd);
    if (size < kCdrHeaderBytes || size > kMaxSampleBytes) {
      drop(DropReason::kWrongSize, "", size < kCdrHeaderBytes ? 0 : size - kCdrHeaderBytes, now);
      return;
    }
    std::array<uint8_t, kMaxSampleBytes> buf;
    ddsi_serdata_to_ser(sd, 0, size, buf.data());
    // Identifier CDR_LE = {0x00, 0x01}; options (bytes 2..3) carry the padding count in the
    // low two bits of byte 3 (XCDR2 writers set it; XCDR1 writers send 0).
    if (buf[0] != 0x00 || buf[1] != 0x01) {
      drop(DropReason::kEncapsulation, "", size - kCdrHeaderBytes, now);
      return;
    }
    const std::size_t padding = buf[3] & 0x3U;
    const std::size_t body =
        size - kCdrHeaderBytes >= padding ? size - kCdrHeaderBytes - padding : 0;
    MasterState state;
    const DecodeStatus st =
        decode(std::span<const uint8_t>(buf.data() + kCdrHeaderBytes, body), state);
    if (!st.ok()) {
      drop(drop_reason_of(st.error), st.field, body, now);
      return;
    }
    if (state.side != side) {
      drop(DropReason::kSideMismatch, "side", body, now);
      return;
    }
    counters.accepted.fetch_add(1, std::memory_order_relaxed);
    on_sample(state, ReceiveInfo{now, si.source_timestamp, writer, identity});
  }

  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<Impl*>(arg);
    ddsi_serdata* sd = nullptr;
    dds_sample_info_t si{};
    self->cb_reader = reader;
    while (dds_takecdr(reader, &sd, 1, &si, DDS_ANY_STATE) > 0) {
      if (si.valid_data) self->handle(sd, si);
      ddsi_serdata_unref(sd);
      sd = nullptr;
    }
  }
};

MasterStateSubscriber::MasterStateSubscriber(DdsParticipant& participant, Side side,
                                             MasterStateHandler on_sample, DropHandler on_drop)
    : impl_(std::make_unique<Impl>()) {
  if (!on_sample) throw std::invalid_argument("MasterStateSubscriber: empty sample handler");
  impl_->side = side;
  impl_->topic = dds_topic_name(participant.config(), side, "master_state");
  impl_->on_sample = std::move(on_sample);
  impl_->on_drop = std::move(on_drop);
  dds_listener_t* listener = dds_create_listener(impl_.get());
  dds_lset_data_available(listener, &Impl::on_data_available);
  try {
    impl_->reader = participant.impl().reader(&openmaster_msgs_msg_dds__MasterState__desc,
                                              impl_->topic, listener);
  } catch (...) {
    dds_delete_listener(listener);
    throw;
  }
  dds_delete_listener(listener);
}

MasterStateSubscriber::~MasterStateSubscriber() {
  // dds_delete waits for a listener call in progress to finish.
  dds_delete(impl_->reader);
}

SubscriberStats MasterStateSubscriber::stats() const { return impl_->counters.snapshot(); }
std::vector<WriterInfo> MasterStateSubscriber::writers() const { return impl_->writers.snapshot(); }
WriterInfo MasterStateSubscriber::writer(uint64_t handle) const {
  return impl_->writers.find(handle);
}
int MasterStateSubscriber::matched_publishers() const {
  return subscription_matched(impl_->reader);
}
bool MasterStateSubscriber::wait_for_publishers(int count, int64_t timeout_ns) const {
  return wait_matched([this] { return matched_publishers(); }, count, timeout_ns);
}
const std::string& MasterStateSubscriber::topic() const { return impl_->topic; }

// ---------------------------------------------------------------------------------------------
// FollowerState

FollowerCheck validate(const FollowerState& s) noexcept {
  const auto side = static_cast<uint8_t>(s.side);
  if (side > 1) return {false, DropReason::kBadSide, "side"};
  if (static_cast<uint8_t>(s.state) > static_cast<uint8_t>(AdapterState::kFault)) {
    return {false, DropReason::kBadEnum, "state"};
  }
  if (static_cast<uint8_t>(s.reason) > static_cast<uint8_t>(kLastHoldReason)) {
    return {false, DropReason::kBadEnum, "reason"};
  }
  if (s.version != kFollowerStateVersion) return {false, DropReason::kUnknownVersion, "version"};
  static constexpr std::array<const char*, 3> kTip{"tip[0]", "tip[1]", "tip[2]"};
  static constexpr std::array<const char*, 3> kTarget{"target[0]", "target[1]", "target[2]"};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!std::isfinite(s.tip_F_m[i])) return {false, DropReason::kNonFinite, kTip[i]};
    if (!std::isfinite(s.target_F_m[i])) return {false, DropReason::kNonFinite, kTarget[i]};
  }
  if (!std::isfinite(s.roll_rad)) return {false, DropReason::kNonFinite, "roll"};
  if (!std::isfinite(s.jaw)) return {false, DropReason::kNonFinite, "jaw"};
  if (!std::isfinite(s.rcm_deviation_m)) return {false, DropReason::kNonFinite, "rcm_deviation"};
  if (s.jaw < 0.0 || s.jaw > 1.0) return {false, DropReason::kRange, "jaw"};
  if (s.rcm_deviation_m < 0.0) return {false, DropReason::kRange, "rcm_deviation"};
  return {};
}

struct FollowerStatePublisher::Impl {
  std::string topic;
  dds_entity_t writer = 0;
};

FollowerStatePublisher::FollowerStatePublisher(DdsParticipant& participant, Side side)
    : impl_(std::make_unique<Impl>()) {
  impl_->topic = dds_topic_name(participant.config(), side, "follower_state");
  impl_->writer =
      participant.impl().writer(&openmaster_msgs_msg_dds__FollowerState__desc, impl_->topic,
                                announce(participant.config(), "follower"));
}

FollowerStatePublisher::~FollowerStatePublisher() { dds_delete(impl_->writer); }

bool FollowerStatePublisher::publish(const FollowerState& s) noexcept {
  openmaster_msgs_msg_dds__FollowerState_ m{};
  m.stamp_ns = s.stamp_ns;
  m.last_master_stamp_ns = s.last_master_stamp_ns;
  m.seq = s.seq;
  m.last_master_seq = s.last_master_seq;
  m.side = static_cast<uint8_t>(s.side);
  m.state = static_cast<uint8_t>(s.state);
  m.reason = static_cast<uint8_t>(s.reason);
  m.version = s.version;
  m.reserved = 0;
  std::memcpy(m.tip, s.tip_F_m.data(), sizeof(m.tip));
  std::memcpy(m.target, s.target_F_m.data(), sizeof(m.target));
  m.roll = s.roll_rad;
  m.jaw = s.jaw;
  m.rcm_deviation = s.rcm_deviation_m;
  return dds_write(impl_->writer, &m) == DDS_RETCODE_OK;
}

int FollowerStatePublisher::matched_subscribers() const {
  return publication_matched(impl_->writer);
}
bool FollowerStatePublisher::wait_for_subscribers(int count, int64_t timeout_ns) const {
  return wait_matched([this] { return matched_subscribers(); }, count, timeout_ns);
}
const std::string& FollowerStatePublisher::topic() const { return impl_->topic; }

struct FollowerStateSubscriber::Impl {
  Side side = Side::kRight;
  std::string topic;
  FollowerStateHandler on_sample;
  DropHandler on_drop;
  Counters counters;
  WriterTable writers{"openmaster.follower"};
  dds_entity_t reader = 0;
  dds_entity_t cb_reader = 0;         // the reader as the listener was given it
  uint64_t writer = 0, identity = 0;  // of the sample being handled

  void drop(DropReason reason, const char* field, int64_t now) {
    counters.by_reason[static_cast<std::size_t>(reason)].fetch_add(1, std::memory_order_relaxed);
    if (on_drop) on_drop(SampleDrop{reason, field, 104, now, writer, identity});
  }

  void handle(const openmaster_msgs_msg_dds__FollowerState_& m, const dds_sample_info_t& si) {
    const int64_t now = monotonic_now_ns();
    counters.received.fetch_add(1, std::memory_order_relaxed);
    writer = si.publication_handle;
    identity = writers.identity(cb_reader, writer);
    // Range-check the raw octets before they become enums.
    if (m.side > 1) return drop(DropReason::kBadSide, "side", now);
    if (m.state > static_cast<uint8_t>(AdapterState::kFault)) {
      return drop(DropReason::kBadEnum, "state", now);
    }
    if (m.reason > static_cast<uint8_t>(kLastHoldReason)) {
      return drop(DropReason::kBadEnum, "reason", now);
    }
    FollowerState s;
    s.stamp_ns = m.stamp_ns;
    s.last_master_stamp_ns = m.last_master_stamp_ns;
    s.seq = m.seq;
    s.last_master_seq = m.last_master_seq;
    s.side = static_cast<Side>(m.side);
    s.state = static_cast<AdapterState>(m.state);
    s.reason = static_cast<HoldReason>(m.reason);
    s.version = m.version;
    std::memcpy(s.tip_F_m.data(), m.tip, sizeof(m.tip));
    std::memcpy(s.target_F_m.data(), m.target, sizeof(m.target));
    s.roll_rad = m.roll;
    s.jaw = m.jaw;
    s.rcm_deviation_m = m.rcm_deviation;
    const FollowerCheck check = validate(s);
    if (!check.ok) return drop(check.reason, check.field, now);
    if (s.side != side) return drop(DropReason::kSideMismatch, "side", now);
    counters.accepted.fetch_add(1, std::memory_order_relaxed);
    on_sample(s, ReceiveInfo{now, si.source_timestamp, writer, identity});
  }

  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<Impl*>(arg);
    openmaster_msgs_msg_dds__FollowerState_ m{};
    void* samples[1] = {&m};
    dds_sample_info_t si{};
    self->cb_reader = reader;
    while (dds_take(reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) self->handle(m, si);
    }
  }
};

FollowerStateSubscriber::FollowerStateSubscriber(DdsParticipant& participant, Side side,
                                                 FollowerStateHandler on_sample,
                                                 DropHandler on_drop)
    : impl_(std::make_unique<Impl>()) {
  if (!on_sample) throw std::invalid_argument("FollowerStateSubscriber: empty sample handler");
  impl_->side = side;
  impl_->topic = dds_topic_name(participant.config(), side, "follower_state");
  impl_->on_sample = std::move(on_sample);
  impl_->on_drop = std::move(on_drop);
  dds_listener_t* listener = dds_create_listener(impl_.get());
  dds_lset_data_available(listener, &Impl::on_data_available);
  try {
    impl_->reader = participant.impl().reader(&openmaster_msgs_msg_dds__FollowerState__desc,
                                              impl_->topic, listener);
  } catch (...) {
    dds_delete_listener(listener);
    throw;
  }
  dds_delete_listener(listener);
}

FollowerStateSubscriber::~FollowerStateSubscriber() { dds_delete(impl_->reader); }

SubscriberStats FollowerStateSubscriber::stats() const { return impl_->counters.snapshot(); }
std::vector<WriterInfo> FollowerStateSubscriber::writers() const {
  return impl_->writers.snapshot();
}
WriterInfo FollowerStateSubscriber::writer(uint64_t handle) const {
  return impl_->writers.find(handle);
}
int FollowerStateSubscriber::matched_publishers() const {
  return subscription_matched(impl_->reader);
}
bool FollowerStateSubscriber::wait_for_publishers(int count, int64_t timeout_ns) const {
  return wait_matched([this] { return matched_publishers(); }, count, timeout_ns);
}
const std::string& FollowerStateSubscriber::topic() const { return impl_->topic; }

// ---------------------------------------------------------------------------------------------
// CRTK view

struct CrtkViewPublisher::Impl {
  std::string frame_id;
  dds_entity_t measured_cp = 0;
  dds_entity_t measured_js = 0;
  dds_entity_t gripper_js = 0;
  dds_entity_t clutch = 0;
  dds_entity_t operating_state = 0;
  // Joint names, kept alive for the writes (the DDS structs point at them).
  std::array<char*, 2> wrist_names{};
  std::array<char*, 1> grasp_names{};
  std::string wrist_q7 = "wrist_q7";
  std::string wrist_q8 = "wrist_q8";
  std::string grasp = "grasp";

  void header(std_msgs_msg_dds__Header_& h, int64_t stamp_ns) {
    fill_time(h.stamp, stamp_ns);
    h.frame_id = frame_id.data();
  }
};

CrtkViewPublisher::CrtkViewPublisher(DdsParticipant& participant, Side side)
    : impl_(std::make_unique<Impl>()) {
  const auto& cfg = participant.config();
  auto& p = participant.impl();
  impl_->frame_id = cfg.world_frame_id;
  impl_->wrist_names = {impl_->wrist_q7.data(), impl_->wrist_q8.data()};
  impl_->grasp_names = {impl_->grasp.data()};
  impl_->measured_cp =
      p.writer(&geometry_msgs_msg_dds__PoseStamped__desc, dds_topic_name(cfg, side, "measured_cp"));
  impl_->measured_js =
      p.writer(&sensor_msgs_msg_dds__JointState__desc, dds_topic_name(cfg, side, "measured_js"));
  impl_->gripper_js = p.writer(&sensor_msgs_msg_dds__JointState__desc,
                               dds_topic_name(cfg, side, "gripper/measured_js"));
  impl_->clutch = p.writer(&sensor_msgs_msg_dds__Joy__desc, dds_topic_name(cfg, side, "clutch"));
  impl_->operating_state = p.writer(&crtk_msgs_msg_dds__OperatingState__desc,
                                    dds_topic_name(cfg, side, "operating_state"));
}

CrtkViewPublisher::~CrtkViewPublisher() {
  dds_delete(impl_->measured_cp);
  dds_delete(impl_->measured_js);
  dds_delete(impl_->gripper_js);
  dds_delete(impl_->clutch);
  dds_delete(impl_->operating_state);
}

bool CrtkViewPublisher::publish(const MasterState& s, int64_t ros_time_ns) noexcept {
  const int64_t stamp = s.has(master_flags::kValid) ? ros_time_ns : 0;
  bool ok = true;

  geometry_msgs_msg_dds__PoseStamped_ cp{};
  impl_->header(cp.header, stamp);
  cp.pose.position.x = s.position_W_m[0];
  cp.pose.position.y = s.position_W_m[1];
  cp.pose.position.z = s.position_W_m[2];
  cp.pose.orientation.x = s.orientation_W_xyzw[0];
  cp.pose.orientation.y = s.orientation_W_xyzw[1];
  cp.pose.orientation.z = s.orientation_W_xyzw[2];
  cp.pose.orientation.w = s.orientation_W_xyzw[3];
  ok = dds_write(impl_->measured_cp, &cp) == DDS_RETCODE_OK && ok;

  // JointState: sequences point at local storage (release = false: DDS never frees them).
  std::array<double, 2> wrist = s.wrist_rad;
  sensor_msgs_msg_dds__JointState_ js{};
  impl_->header(js.header, s.has(master_flags::kWristOk) ? stamp : 0);
  js.name._length = js.name._maximum = 2;
  js.name._buffer = impl_->wrist_names.data();
  js.position._length = js.position._maximum = 2;
  js.position._buffer = wrist.data();
  ok = dds_write(impl_->measured_js, &js) == DDS_RETCODE_OK && ok;

  double grasp = s.grasp;
  sensor_msgs_msg_dds__JointState_ gj{};
  impl_->header(gj.header, s.has(master_flags::kGraspOk) ? stamp : 0);
  gj.name._length = gj.name._maximum = 1;
  gj.name._buffer = impl_->grasp_names.data();
  gj.position._length = gj.position._maximum = 1;
  gj.position._buffer = &grasp;
  ok = dds_write(impl_->gripper_js, &gj) == DDS_RETCODE_OK && ok;

  int32_t button = s.clutch == 1 ? 1 : 0;
  sensor_msgs_msg_dds__Joy_ joy{};
  impl_->header(joy.header, stamp);
  joy.buttons._length = joy.buttons._maximum = 1;
  joy.buttons._buffer = &button;
  ok = dds_write(impl_->clutch, &joy) == DDS_RETCODE_OK && ok;
  return ok;
}

bool CrtkViewPublisher::publish_operating_state(CrtkState state, bool is_homed, bool is_busy,
                                                int64_t ros_time_ns) noexcept {
  crtk_msgs_msg_dds__OperatingState_ os{};
  impl_->header(os.header, ros_time_ns);
  os.state = const_cast<char*>(crtk_state_name(state));
  os.is_homed = is_homed;
  os.is_busy = is_busy;
  return dds_write(impl_->operating_state, &os) == DDS_RETCODE_OK;
}

int CrtkViewPublisher::matched_subscribers() const {
  return publication_matched(impl_->measured_cp);
}
bool CrtkViewPublisher::wait_for_subscribers(int count, int64_t timeout_ns) const {
  return wait_matched([this] { return matched_subscribers(); }, count, timeout_ns);
}

}  // namespace openmaster::link
