#include "link/ros2_joint.hpp"

#include <dds/dds.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <thread>

#include "sensor_msgs/msg/JointState.h"
#include "std_msgs/msg/Float64MultiArray.h"
#include "trajectory_msgs/msg/JointTrajectory.h"

namespace openmaster::link {

namespace {

int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

std::string dds_error(const char* what, dds_return_t rc, const std::string& topic) {
  return std::string("DDS: ") + what + " failed: " + dds_strretcode(rc < 0 ? rc : -rc) +
         " (topic " + topic + ")";
}

void fill_time(builtin_interfaces_msg_dds__Time_& t, int64_t ros_time_ns) {
  int64_t sec = ros_time_ns / 1'000'000'000;
  int64_t nsec = ros_time_ns % 1'000'000'000;
  if (nsec < 0) {
    nsec += 1'000'000'000;
    sec -= 1;
  }
  t.sec = static_cast<int32_t>(sec);
  t.nanosec = static_cast<uint32_t>(nsec);
}

int64_t time_ns(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<int64_t>(t.sec) * 1'000'000'000 + static_cast<int64_t>(t.nanosec);
}

// A participant of its own on the domain `participant` created (and so with its configuration:
// the loopback confinement). The DdsParticipant must outlive it.
dds_entity_t own_participant(DdsParticipant& participant, const std::string& topic) {
  const dds_entity_t p = dds_create_participant(
      static_cast<dds_domainid_t>(participant.domain_id()), nullptr, nullptr);
  if (p < 0) throw std::runtime_error(dds_error("dds_create_participant", p, topic));
  return p;
}

struct Qos {
  dds_qos_t* q;
  Qos(const Ros2Qos& r, const std::string& partition) : q(dds_create_qos()) {
    if (r.reliable) {
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    } else {
      dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
    }
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, r.depth);
    const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(q, 1, &xcdr1);
    if (!partition.empty()) dds_qset_partition1(q, partition.c_str());
  }
  ~Qos() { dds_delete_qos(q); }
  Qos(const Qos&) = delete;
  Qos& operator=(const Qos&) = delete;
};

void check_qos(const Ros2Qos& q, const std::string& topic) {
  if (q.depth < 1) {
    throw std::invalid_argument("ROS 2 QoS of " + topic + ": depth: expected >= 1, got " +
                                std::to_string(q.depth));
  }
}

void check_names(const std::vector<std::string>& names, const std::string& topic) {
  if (names.empty() || names.size() > kMaxJoints) {
    throw std::invalid_argument("joint names of " + topic + ": expected 1.." +
                                std::to_string(kMaxJoints) + " names, got " +
                                std::to_string(names.size()));
  }
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (names[i].empty()) {
      throw std::invalid_argument("joint names of " + topic + ": name " + std::to_string(i) +
                                  " is empty");
    }
    for (std::size_t k = 0; k < i; ++k) {
      if (names[k] == names[i]) {
        throw std::invalid_argument("joint names of " + topic + ": '" + names[i] +
                                    "' appears twice");
      }
    }
  }
}

bool wait_until(const std::function<int()>& now_count, int count, int64_t timeout_ns) {
  const int64_t deadline = monotonic_ns() + timeout_ns;
  while (true) {
    if (now_count() >= count) return true;
    if (monotonic_ns() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace

const char* joint_message_type_name(JointMessageType t) {
  switch (t) {
    case JointMessageType::kJointState:
      return "sensor_msgs/msg/JointState";
    case JointMessageType::kFloat64MultiArray:
      return "std_msgs/msg/Float64MultiArray";
    case JointMessageType::kJointTrajectory:
      return "trajectory_msgs/msg/JointTrajectory";
  }
  return "?";
}

const char* joint_sample_error_name(JointSampleError e) {
  switch (e) {
    case JointSampleError::kNone:
      return "none";
    case JointSampleError::kMissingName:
      return "missing joint name";
    case JointSampleError::kLengthMismatch:
      return "array lengths differ from the names";
    case JointSampleError::kNonFinite:
      return "NaN or Inf";
    case JointSampleError::kTooManyJoints:
      return "too many joints";
    case JointSampleError::kDuplicateName:
      return "joint name twice";
  }
  return "?";
}

std::string ros2_dds_topic(std::string_view ros_topic, std::string_view what) {
  const std::string t(ros_topic);
  auto bad = [&](const std::string& why) {
    return std::invalid_argument(std::string(what) + ": ROS topic '" + t + "' " + why);
  };
  if (t.empty()) throw bad("is empty");
  if (t.front() != '/') throw bad("must be absolute (start with '/')");
  if (t.size() < 2 || t.back() == '/') throw bad("must not end with '/'");
  for (std::size_t i = 0; i < t.size(); ++i) {
    const char c = t[i];
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '/';
    if (!ok) throw bad(std::string("holds '") + c + "' (allowed: letters, digits, _ and /)");
    if (c == '/' && i + 1 < t.size() && t[i + 1] == '/') throw bad("holds '//'");
  }
  return "rt" + t;
}

// ---------------------------------------------------------------------------------------------
struct JointWriter::Impl {
  std::string topic;
  JointMessageType type = JointMessageType::kJointState;
  dds_entity_t participant = 0;
  dds_entity_t writer = 0;
  std::vector<std::string> names;
  std::array<char*, kMaxJoints> name_ptrs{};
  std::size_t n = 0;
  char empty_frame[1] = {'\0'};
  builtin_interfaces_msg_dds__Duration_ period{};
};

JointWriter::JointWriter(DdsParticipant& participant, const std::string& ros_topic,
                         JointMessageType type, const std::vector<std::string>& names, Ros2Qos qos,
                         double period_s)
    : impl_(std::make_unique<Impl>()) {
  impl_->topic = ros2_dds_topic(ros_topic, "joint writer");
  check_names(names, impl_->topic);
  check_qos(qos, impl_->topic);
  if (!(period_s > 0.0) || period_s > 1.0) {
    throw std::invalid_argument("joint writer " + impl_->topic +
                                ": period: expected (0, 1] s, got " + std::to_string(period_s));
  }
  impl_->type = type;
  impl_->names = names;
  impl_->n = names.size();
  for (std::size_t i = 0; i < impl_->n; ++i) impl_->name_ptrs[i] = impl_->names[i].data();
  const auto ns = static_cast<int64_t>(std::llround(period_s * 1e9));
  impl_->period.sec = static_cast<int32_t>(ns / 1'000'000'000);
  impl_->period.nanosec = static_cast<uint32_t>(ns % 1'000'000'000);
  const dds_topic_descriptor_t* desc = &sensor_msgs_msg_dds__JointState__desc;
  if (type == JointMessageType::kFloat64MultiArray)
    desc = &std_msgs_msg_dds__Float64MultiArray__desc;
  if (type == JointMessageType::kJointTrajectory)
    desc = &trajectory_msgs_msg_dds__JointTrajectory__desc;
  impl_->participant = own_participant(participant, impl_->topic);
  const dds_entity_t t =
      dds_create_topic(impl_->participant, desc, impl_->topic.c_str(), nullptr, nullptr);
  if (t < 0) {
    dds_delete(impl_->participant);
    throw std::runtime_error(dds_error("dds_create_topic", t, impl_->topic));
  }
  const Qos q(qos, participant.config().partition);
  impl_->writer = dds_create_writer(impl_->participant, t, q.q, nullptr);
  if (impl_->writer < 0) {
    const dds_entity_t rc = impl_->writer;
    dds_delete(impl_->participant);
    throw std::runtime_error(dds_error("dds_create_writer", rc, impl_->topic));
  }
}

JointWriter::~JointWriter() { dds_delete(impl_->participant); }

bool JointWriter::publish(std::span<const double> position, std::span<const double> velocity,
                          int64_t ros_time_ns) noexcept {
  Impl& m = *impl_;
  if (position.size() != m.n || (!velocity.empty() && velocity.size() != m.n)) return false;
  // Sequences point at the caller's storage and ours (release = false: DDS never frees them).
  std::array<double, kMaxJoints> pos{};
  std::array<double, kMaxJoints> vel{};
  std::memcpy(pos.data(), position.data(), m.n * sizeof(double));
  if (!velocity.empty()) std::memcpy(vel.data(), velocity.data(), m.n * sizeof(double));
  const auto n = static_cast<uint32_t>(m.n);
  const uint32_t nv = velocity.empty() ? 0 : n;
  dds_return_t rc = DDS_RETCODE_ERROR;
  switch (m.type) {
    case JointMessageType::kJointState: {
      sensor_msgs_msg_dds__JointState_ js{};
      fill_time(js.header.stamp, ros_time_ns);
      js.header.frame_id = m.empty_frame;
      js.name._length = js.name._maximum = n;
      js.name._buffer = m.name_ptrs.data();
      js.position._length = js.position._maximum = n;
      js.position._buffer = pos.data();
      js.velocity._length = js.velocity._maximum = nv;
      js.velocity._buffer = nv > 0 ? vel.data() : nullptr;
      rc = dds_write(m.writer, &js);
      break;
    }
    case JointMessageType::kFloat64MultiArray: {
      // One value per configured joint, in configured order (the controller's `joints`).
      std_msgs_msg_dds__Float64MultiArray_ fa{};
      fa.data._length = fa.data._maximum = n;
      fa.data._buffer = pos.data();
      rc = dds_write(m.writer, &fa);
      break;
    }
    case JointMessageType::kJointTrajectory: {
      trajectory_msgs_msg_dds__JointTrajectoryPoint_ pt{};
      pt.positions._length = pt.positions._maximum = n;
      pt.positions._buffer = pos.data();
      pt.velocities._length = pt.velocities._maximum = nv;
      pt.velocities._buffer = nv > 0 ? vel.data() : nullptr;
      pt.time_from_start = m.period;
      trajectory_msgs_msg_dds__JointTrajectory_ jt{};
      // Stamp 0: "start now" for a joint trajectory controller (a wall-clock stamp of the
      // sender would be compared with the controller's clock).
      fill_time(jt.header.stamp, 0);
      jt.header.frame_id = m.empty_frame;
      jt.joint_names._length = jt.joint_names._maximum = n;
      jt.joint_names._buffer = m.name_ptrs.data();
      jt.points._length = jt.points._maximum = 1;
      jt.points._buffer = &pt;
      rc = dds_write(m.writer, &jt);
      break;
    }
  }
  (void)ros_time_ns;
  return rc == DDS_RETCODE_OK;
}

int JointWriter::matched_subscribers() const {
  dds_publication_matched_status_t st{};
  if (dds_get_publication_matched_status(impl_->writer, &st) < 0) return 0;
  return static_cast<int>(st.current_count);
}
bool JointWriter::wait_for_subscribers(int count, int64_t timeout_ns) const {
  return wait_until([this] { return matched_subscribers(); }, count, timeout_ns);
}
const std::string& JointWriter::topic() const { return impl_->topic; }

// ---------------------------------------------------------------------------------------------
struct JointStateReader::Impl {
  std::string topic;
  std::vector<std::string> names;
  std::size_t required = 0;
  JointSampleHandler handler;
  dds_entity_t participant = 0;
  dds_entity_t reader = 0;
  std::atomic<uint64_t> received{0}, malformed{0};

  // Matches one message to the names; runs on CycloneDDS's thread.
  void handle(const sensor_msgs_msg_dds__JointState_& m, const dds_sample_info_t& si) {
    JointSample s;
    s.receive_ns = monotonic_ns();
    s.stamp_ros_ns = time_ns(m.header.stamp);
    s.writer = si.publication_handle;
    received.fetch_add(1, std::memory_order_relaxed);
    const uint32_t n = m.name._length;
    auto fail = [&](JointSampleError e, int joint) {
      s.error = e;
      s.joint = joint;
      s.count = 0;
      s.position.fill(0.0);
      s.velocity.fill(0.0);
      malformed.fetch_add(1, std::memory_order_relaxed);
      handler(s);
    };
    if (n > kMaxJoints * 4) return fail(JointSampleError::kTooManyJoints, -1);
    if (m.position._length != n || (m.velocity._length != 0 && m.velocity._length != n) ||
        (m.effort._length != 0 && m.effort._length != n)) {
      return fail(JointSampleError::kLengthMismatch, -1);
    }
    s.has_velocity = m.velocity._length == n && n > 0;
    for (std::size_t j = 0; j < names.size(); ++j) {
      int found = -1;
      for (uint32_t k = 0; k < n; ++k) {
        const char* name = m.name._buffer[k];
        if (name != nullptr && names[j] == name) {
          if (found >= 0) return fail(JointSampleError::kDuplicateName, static_cast<int>(j));
          found = static_cast<int>(k);
        }
      }
      if (found < 0) {
        if (j < required) return fail(JointSampleError::kMissingName, static_cast<int>(j));
        continue;
      }
      const double p = m.position._buffer[found];
      const double v = s.has_velocity ? m.velocity._buffer[found] : 0.0;
      if (!std::isfinite(p) || !std::isfinite(v)) {
        return fail(JointSampleError::kNonFinite, static_cast<int>(j));
      }
      s.present[j] = true;
      s.position[j] = p;
      s.velocity[j] = v;
    }
    s.count = static_cast<int>(names.size());
    handler(s);
  }

  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<Impl*>(arg);
    sensor_msgs_msg_dds__JointState_ m{};
    void* samples[1] = {&m};
    dds_sample_info_t si{};
    while (dds_take(reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) self->handle(m, si);
      // dds_take allocated the sequences and strings into m: free them, keep m.
      dds_sample_free(&m, &sensor_msgs_msg_dds__JointState__desc, DDS_FREE_CONTENTS);
      m = sensor_msgs_msg_dds__JointState_{};
    }
  }
};

JointStateReader::JointStateReader(DdsParticipant& participant, const std::string& ros_topic,
                                   const std::vector<std::string>& names, std::size_t required,
                                   Ros2Qos qos, JointSampleHandler handler)
    : impl_(std::make_unique<Impl>()) {
  impl_->topic = ros2_dds_topic(ros_topic, "joint state reader");
  check_names(names, impl_->topic);
  check_qos(qos, impl_->topic);
  if (required > names.size()) {
    throw std::invalid_argument("joint state reader " + impl_->topic + ": " +
                                std::to_string(required) + " required names of " +
                                std::to_string(names.size()));
  }
  if (!handler) throw std::invalid_argument("joint state reader " + impl_->topic + ": no handler");
  impl_->names = names;
  impl_->required = required;
  impl_->handler = std::move(handler);
  impl_->participant = own_participant(participant, impl_->topic);
  const dds_entity_t t =
      dds_create_topic(impl_->participant, &sensor_msgs_msg_dds__JointState__desc,
                       impl_->topic.c_str(), nullptr, nullptr);
  if (t < 0) {
    dds_delete(impl_->participant);
    throw std::runtime_error(dds_error("dds_create_topic", t, impl_->topic));
  }
  const Qos q(qos, participant.config().partition);
  dds_listener_t* listener = dds_create_listener(impl_.get());
  dds_lset_data_available(listener, &Impl::on_data_available);
  impl_->reader = dds_create_reader(impl_->participant, t, q.q, listener);
  dds_delete_listener(listener);
  if (impl_->reader < 0) {
    const dds_entity_t rc = impl_->reader;
    dds_delete(impl_->participant);
    throw std::runtime_error(dds_error("dds_create_reader", rc, impl_->topic));
  }
}

// dds_delete waits for a listener call in progress to finish.
JointStateReader::~JointStateReader() { dds_delete(impl_->participant); }

uint64_t JointStateReader::received() const { return impl_->received.load(); }
uint64_t JointStateReader::malformed() const { return impl_->malformed.load(); }
int JointStateReader::matched_publishers() const {
  dds_subscription_matched_status_t st{};
  if (dds_get_subscription_matched_status(impl_->reader, &st) < 0) return 0;
  return static_cast<int>(st.current_count);
}
bool JointStateReader::wait_for_publishers(int count, int64_t timeout_ns) const {
  return wait_until([this] { return matched_publishers(); }, count, timeout_ns);
}
const std::string& JointStateReader::topic() const { return impl_->topic; }

// ---------------------------------------------------------------------------------------------
struct RawJointStateWriter::Impl {
  std::string topic;
  dds_entity_t participant = 0;
  dds_entity_t writer = 0;
};

RawJointStateWriter::RawJointStateWriter(DdsParticipant& participant, const std::string& ros_topic,
                                         Ros2Qos qos)
    : impl_(std::make_unique<Impl>()) {
  impl_->topic = ros2_dds_topic(ros_topic, "raw joint state writer");
  check_qos(qos, impl_->topic);
  impl_->participant = own_participant(participant, impl_->topic);
  const dds_entity_t t =
      dds_create_topic(impl_->participant, &sensor_msgs_msg_dds__JointState__desc,
                       impl_->topic.c_str(), nullptr, nullptr);
  if (t < 0) {
    dds_delete(impl_->participant);
    throw std::runtime_error(dds_error("dds_create_topic", t, impl_->topic));
  }
  const Qos q(qos, participant.config().partition);
  impl_->writer = dds_create_writer(impl_->participant, t, q.q, nullptr);
  if (impl_->writer < 0) {
    const dds_entity_t rc = impl_->writer;
    dds_delete(impl_->participant);
    throw std::runtime_error(dds_error("dds_create_writer", rc, impl_->topic));
  }
}

RawJointStateWriter::~RawJointStateWriter() { dds_delete(impl_->participant); }

bool RawJointStateWriter::publish(const std::vector<std::string>& names,
                                  const std::vector<double>& position,
                                  const std::vector<double>& velocity, int64_t ros_time_ns) {
  std::vector<std::string> owned = names;
  std::vector<char*> ptrs;
  for (auto& s : owned) ptrs.push_back(s.data());
  std::vector<double> pos = position;
  std::vector<double> vel = velocity;
  char frame[1] = {'\0'};
  sensor_msgs_msg_dds__JointState_ js{};
  fill_time(js.header.stamp, ros_time_ns);
  js.header.frame_id = frame;
  js.name._length = js.name._maximum = static_cast<uint32_t>(ptrs.size());
  js.name._buffer = ptrs.empty() ? nullptr : ptrs.data();
  js.position._length = js.position._maximum = static_cast<uint32_t>(pos.size());
  js.position._buffer = pos.empty() ? nullptr : pos.data();
  js.velocity._length = js.velocity._maximum = static_cast<uint32_t>(vel.size());
  js.velocity._buffer = vel.empty() ? nullptr : vel.data();
  return dds_write(impl_->writer, &js) == DDS_RETCODE_OK;
}

}  // namespace openmaster::link
