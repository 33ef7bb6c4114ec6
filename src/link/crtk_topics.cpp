#include "link/crtk_topics.hpp"

#include <dds/dds.h>

#include <atomic>
#include <cmath>
#include <cstring>
#include <ctime>
#include <stdexcept>

#include "crtk_msgs/msg/OperatingState.h"
#include "crtk_msgs/msg/StringStamped.h"
#include "geometry_msgs/msg/PoseStamped.h"

namespace openmaster::link {

namespace {

int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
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

// One topic endpoint on a participant of its own in `p`'s domain (its configuration: loopback).
struct Entity {
  std::string topic;
  dds_entity_t participant = 0;
  dds_entity_t entity = 0;
  Entity(DdsParticipant& p, const std::string& ros_topic, const char* what,
         const dds_topic_descriptor_t* desc, Ros2Qos q, bool writer, const dds_listener_t* l) {
    topic = ros2_dds_topic(ros_topic, what);
    if (q.depth < 1) {
      throw std::invalid_argument(std::string(what) + " " + topic + ": QoS depth: expected >= 1");
    }
    auto fail = [&](const char* call, dds_return_t rc) {
      if (participant > 0) dds_delete(participant);
      throw std::runtime_error(std::string("DDS: ") + call + " failed: " +
                               dds_strretcode(rc < 0 ? rc : -rc) + " (topic " + topic + ")");
    };
    participant =
        dds_create_participant(static_cast<dds_domainid_t>(p.domain_id()), nullptr, nullptr);
    if (participant < 0) fail("dds_create_participant", participant);
    const dds_entity_t t = dds_create_topic(participant, desc, topic.c_str(), nullptr, nullptr);
    if (t < 0) fail("dds_create_topic", t);
    dds_qos_t* qos = dds_create_qos();
    if (q.reliable) {
      dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    } else {
      dds_qset_reliability(qos, DDS_RELIABILITY_BEST_EFFORT, 0);
    }
    dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, q.depth);
    const dds_data_representation_id_t xcdr1 = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(qos, 1, &xcdr1);
    if (!p.config().partition.empty()) dds_qset_partition1(qos, p.config().partition.c_str());
    entity = writer ? dds_create_writer(participant, t, qos, nullptr)
                    : dds_create_reader(participant, t, qos, l);
    dds_delete_qos(qos);
    if (entity < 0) fail(writer ? "dds_create_writer" : "dds_create_reader", entity);
  }
  ~Entity() { dds_delete(participant); }  // waits for a listener call in progress
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  [[nodiscard]] int pub_matched() const {
    dds_publication_matched_status_t st{};
    if (dds_get_publication_matched_status(entity, &st) < 0) return 0;
    return static_cast<int>(st.current_count);
  }
  [[nodiscard]] int sub_matched() const {
    dds_subscription_matched_status_t st{};
    if (dds_get_subscription_matched_status(entity, &st) < 0) return 0;
    return static_cast<int>(st.current_count);
  }
};

// Creates the reader of `Impl` with its on_data_available listener.
template <class Impl>
std::unique_ptr<Entity> make_reader(Impl* impl, DdsParticipant& p, const std::string& topic,
                                    const char* what, const dds_topic_descriptor_t* desc,
                                    Ros2Qos q) {
  dds_listener_t* l = dds_create_listener(impl);
  dds_lset_data_available(l, &Impl::on_data_available);
  try {
    auto e = std::make_unique<Entity>(p, topic, what, desc, q, false, l);
    dds_delete_listener(l);
    return e;
  } catch (...) {
    dds_delete_listener(l);
    throw;
  }
}

}  // namespace

// --- PoseStamped ------------------------------------------------------------------------------
struct PoseWriter::Impl {
  std::unique_ptr<Entity> e;
  std::string frame_id;
};

PoseWriter::PoseWriter(DdsParticipant& participant, const std::string& ros_topic,
                       const std::string& frame_id, Ros2Qos qos)
    : impl_(std::make_unique<Impl>()) {
  impl_->frame_id = frame_id;
  impl_->e =
      std::make_unique<Entity>(participant, ros_topic, "pose writer",
                               &geometry_msgs_msg_dds__PoseStamped__desc, qos, true, nullptr);
}
PoseWriter::~PoseWriter() = default;

bool PoseWriter::publish(const CrtkPose& pose) noexcept {
  geometry_msgs_msg_dds__PoseStamped_ m{};
  fill_time(m.header.stamp, pose.stamp_ros_ns);
  m.header.frame_id = impl_->frame_id.data();
  m.pose.position.x = pose.position_m[0];
  m.pose.position.y = pose.position_m[1];
  m.pose.position.z = pose.position_m[2];
  m.pose.orientation.x = pose.orientation_xyzw[0];
  m.pose.orientation.y = pose.orientation_xyzw[1];
  m.pose.orientation.z = pose.orientation_xyzw[2];
  m.pose.orientation.w = pose.orientation_xyzw[3];
  return dds_write(impl_->e->entity, &m) == DDS_RETCODE_OK;
}
int PoseWriter::matched_subscribers() const { return impl_->e->pub_matched(); }
const std::string& PoseWriter::topic() const { return impl_->e->topic; }

struct PoseReader::Impl {
  std::unique_ptr<Entity> e;
  std::function<void(const CrtkPose&)> handler;
  std::atomic<uint64_t> received{0}, malformed{0};
  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<Impl*>(arg);
    geometry_msgs_msg_dds__PoseStamped_ m{};
    void* samples[1] = {&m};
    dds_sample_info_t si{};
    while (dds_take(reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) {
        self->received.fetch_add(1, std::memory_order_relaxed);
        CrtkPose p;
        p.receive_ns = monotonic_ns();
        p.stamp_ros_ns = time_ns(m.header.stamp);
        p.valid = p.stamp_ros_ns != 0;
        p.position_m = {m.pose.position.x, m.pose.position.y, m.pose.position.z};
        p.orientation_xyzw = {m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
                              m.pose.orientation.w};
        bool finite = true;
        double n2 = 0.0;
        for (const double v : p.position_m) finite = finite && std::isfinite(v);
        for (const double v : p.orientation_xyzw) {
          finite = finite && std::isfinite(v);
          n2 += v * v;
        }
        if (p.valid && (!finite || std::abs(n2 - 1.0) > 1e-3)) {
          self->malformed.fetch_add(1, std::memory_order_relaxed);
        } else {
          if (!p.valid) {  // CRTK invalid data: content not used
            p.position_m = {};
            p.orientation_xyzw = {0, 0, 0, 1};
          }
          self->handler(p);
        }
      }
      dds_sample_free(&m, &geometry_msgs_msg_dds__PoseStamped__desc, DDS_FREE_CONTENTS);
      m = geometry_msgs_msg_dds__PoseStamped_{};
    }
  }
};

PoseReader::PoseReader(DdsParticipant& participant, const std::string& ros_topic, Ros2Qos qos,
                       std::function<void(const CrtkPose&)> handler)
    : impl_(std::make_unique<Impl>()) {
  if (!handler) throw std::invalid_argument("pose reader " + ros_topic + ": no handler");
  impl_->handler = std::move(handler);
  impl_->e = make_reader(impl_.get(), participant, ros_topic, "pose reader",
                         &geometry_msgs_msg_dds__PoseStamped__desc, qos);
}
PoseReader::~PoseReader() { impl_->e.reset(); }
uint64_t PoseReader::received() const { return impl_->received.load(); }
uint64_t PoseReader::malformed() const { return impl_->malformed.load(); }
int PoseReader::matched_publishers() const { return impl_->e->sub_matched(); }
const std::string& PoseReader::topic() const { return impl_->e->topic; }

// --- StringStamped ----------------------------------------------------------------------------
struct StringStampedWriter::Impl {
  std::unique_ptr<Entity> e;
  char empty[1] = {'\0'};
};

StringStampedWriter::StringStampedWriter(DdsParticipant& participant, const std::string& ros_topic,
                                         Ros2Qos qos)
    : impl_(std::make_unique<Impl>()) {
  impl_->e = std::make_unique<Entity>(participant, ros_topic, "state command writer",
                                      &crtk_msgs_msg_dds__StringStamped__desc, qos, true, nullptr);
}
StringStampedWriter::~StringStampedWriter() = default;
bool StringStampedWriter::publish(const char* text, int64_t ros_time_ns) noexcept {
  crtk_msgs_msg_dds__StringStamped_ m{};
  fill_time(m.header.stamp, ros_time_ns);
  m.header.frame_id = impl_->empty;
  m.string = const_cast<char*>(text);
  return dds_write(impl_->e->entity, &m) == DDS_RETCODE_OK;
}
int StringStampedWriter::matched_subscribers() const { return impl_->e->pub_matched(); }
const std::string& StringStampedWriter::topic() const { return impl_->e->topic; }

struct StringStampedReader::Impl {
  std::unique_ptr<Entity> e;
  std::function<void(const CrtkString&)> handler;
  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<Impl*>(arg);
    crtk_msgs_msg_dds__StringStamped_ m{};
    void* samples[1] = {&m};
    dds_sample_info_t si{};
    while (dds_take(reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) {
        CrtkString s;
        s.receive_ns = monotonic_ns();
        s.stamp_ros_ns = time_ns(m.header.stamp);
        if (m.string != nullptr) std::strncpy(s.text.data(), m.string, s.text.size() - 1);
        self->handler(s);
      }
      dds_sample_free(&m, &crtk_msgs_msg_dds__StringStamped__desc, DDS_FREE_CONTENTS);
      m = crtk_msgs_msg_dds__StringStamped_{};
    }
  }
};

StringStampedReader::StringStampedReader(DdsParticipant& participant, const std::string& ros_topic,
                                         Ros2Qos qos,
                                         std::function<void(const CrtkString&)> handler)
    : impl_(std::make_unique<Impl>()) {
  if (!handler) throw std::invalid_argument("state command reader " + ros_topic + ": no handler");
  impl_->handler = std::move(handler);
  impl_->e = make_reader(impl_.get(), participant, ros_topic, "state command reader",
                         &crtk_msgs_msg_dds__StringStamped__desc, qos);
}
StringStampedReader::~StringStampedReader() { impl_->e.reset(); }
int StringStampedReader::matched_publishers() const { return impl_->e->sub_matched(); }

// --- OperatingState ---------------------------------------------------------------------------
struct OperatingStateWriter::Impl {
  std::unique_ptr<Entity> e;
  char empty[1] = {'\0'};
};

OperatingStateWriter::OperatingStateWriter(DdsParticipant& participant,
                                           const std::string& ros_topic, Ros2Qos qos)
    : impl_(std::make_unique<Impl>()) {
  impl_->e = std::make_unique<Entity>(participant, ros_topic, "operating state writer",
                                      &crtk_msgs_msg_dds__OperatingState__desc, qos, true, nullptr);
}
OperatingStateWriter::~OperatingStateWriter() = default;
bool OperatingStateWriter::publish(const CrtkOperating& s) noexcept {
  crtk_msgs_msg_dds__OperatingState_ m{};
  fill_time(m.header.stamp, s.stamp_ros_ns);
  m.header.frame_id = impl_->empty;
  m.state = const_cast<char*>(crtk_state_name(s.state));
  m.is_homed = s.is_homed;
  m.is_busy = s.is_busy;
  return dds_write(impl_->e->entity, &m) == DDS_RETCODE_OK;
}
int OperatingStateWriter::matched_subscribers() const { return impl_->e->pub_matched(); }

struct OperatingStateReader::Impl {
  std::unique_ptr<Entity> e;
  std::function<void(const CrtkOperating&)> handler;
  std::atomic<uint64_t> malformed{0};
  static void on_data_available(dds_entity_t reader, void* arg) {
    auto* self = static_cast<Impl*>(arg);
    crtk_msgs_msg_dds__OperatingState_ m{};
    void* samples[1] = {&m};
    dds_sample_info_t si{};
    while (dds_take(reader, samples, &si, 1, 1) > 0) {
      if (si.valid_data) {
        CrtkOperating s;
        s.receive_ns = monotonic_ns();
        s.stamp_ros_ns = time_ns(m.header.stamp);
        s.is_homed = m.is_homed;
        s.is_busy = m.is_busy;
        bool known = false;
        for (const CrtkState c :
             {CrtkState::kDisabled, CrtkState::kEnabled, CrtkState::kPaused, CrtkState::kFault}) {
          if (m.state != nullptr && std::strcmp(m.state, crtk_state_name(c)) == 0) {
            s.state = c;
            known = true;
          }
        }
        if (known) {
          self->handler(s);
        } else {
          self->malformed.fetch_add(1, std::memory_order_relaxed);
        }
      }
      dds_sample_free(&m, &crtk_msgs_msg_dds__OperatingState__desc, DDS_FREE_CONTENTS);
      m = crtk_msgs_msg_dds__OperatingState_{};
    }
  }
};

OperatingStateReader::OperatingStateReader(DdsParticipant& participant,
                                           const std::string& ros_topic, Ros2Qos qos,
                                           std::function<void(const CrtkOperating&)> handler)
    : impl_(std::make_unique<Impl>()) {
  if (!handler) throw std::invalid_argument("operating state reader " + ros_topic + ": no handler");
  impl_->handler = std::move(handler);
  impl_->e = make_reader(impl_.get(), participant, ros_topic, "operating state reader",
                         &crtk_msgs_msg_dds__OperatingState__desc, qos);
}
OperatingStateReader::~OperatingStateReader() { impl_->e.reset(); }
uint64_t OperatingStateReader::malformed() const { return impl_->malformed.load(); }
int OperatingStateReader::matched_publishers() const { return impl_->e->sub_matched(); }

}  // namespace openmaster::link
