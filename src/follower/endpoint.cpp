#include "follower/endpoint.hpp"

#include <cmath>
#include <utility>

#include "core/config.hpp"

namespace openmaster::follower {

const char* endpoint_kind_name(EndpointKind k) {
  switch (k) {
    case EndpointKind::kSim:
      return "sim";
    case EndpointKind::kRos2Joint:
      return "ros2_joint";
    case EndpointKind::kCrtk:
      return "crtk";
  }
  return "?";
}

const char* endpoint_fault_name(EndpointFault f) {
  switch (f) {
    case EndpointFault::kNone:
      return "none";
    case EndpointFault::kNoFeedback:
      return "no_feedback";
    case EndpointFault::kFeedbackStale:
      return "feedback_stale";
    case EndpointFault::kFeedbackMalformed:
      return "feedback_malformed";
    case EndpointFault::kFeedbackFrozen:
      return "feedback_frozen";
    case EndpointFault::kDiverged:
      return "diverged";
    case EndpointFault::kRobotFault:
      return "robot_fault";
    case EndpointFault::kRobotNotReady:
      return "robot_not_ready";
  }
  return "?";
}

namespace {
void require(bool ok, const char* source, const std::string& key, const std::string& what) {
  if (!ok) throw core::ConfigError(std::string(source) + ": ros2_joint." + key + ": " + what);
}
}  // namespace

void validate(const Ros2JointConfig& c, const char* source) {
  require(c.joint_names.size() == 7, source, "joint_names",
          "expected 7 names (FR3 joints 1..7), got " + std::to_string(c.joint_names.size()));
  for (std::size_t i = 0; i < c.joint_names.size(); ++i) {
    require(!c.joint_names[i].empty(), source, "joint_names[" + std::to_string(i) + "]",
            "is empty");
    for (std::size_t k = 0; k < i; ++k) {
      require(c.joint_names[k] != c.joint_names[i], source, "joint_names",
              "'" + c.joint_names[i] + "' appears twice");
    }
    require(c.joint_names[i] != c.jaw_joint, source, "jaw_joint",
            "'" + c.jaw_joint + "' is also an arm joint");
  }
  require(c.command_topic != c.feedback_topic, source, "feedback_topic",
          "must differ from command_topic ('" + c.command_topic + "')");
  require(std::isfinite(c.jaw_open_rad) && std::isfinite(c.jaw_closed_rad), source, "jaw_open_rad",
          "expected finite jaw positions");
  require(c.publish_rate_hz >= 1.0 && c.publish_rate_hz <= 1000.0, source, "publish_rate_hz",
          "expected [1, 1000] Hz, got " + std::to_string(c.publish_rate_hz));
  require(c.history_depth >= 1 && c.history_depth <= 1000, source, "history_depth",
          "expected 1..1000, got " + std::to_string(c.history_depth));
  require(c.feedback_timeout_s >= 0.002 && c.feedback_timeout_s <= 1.0, source,
          "feedback_timeout_s",
          "expected [0.002, 1] s, got " + std::to_string(c.feedback_timeout_s));
  require(c.divergence_max_rad > 0.0 && c.divergence_max_rad <= 1.0, source, "divergence_max_rad",
          "expected (0, 1] rad, got " + std::to_string(c.divergence_max_rad));
  require(c.frozen_command_rad > 0.0 && c.frozen_command_rad <= 0.1, source, "frozen_command_rad",
          "expected (0, 0.1] rad, got " + std::to_string(c.frozen_command_rad));
  require(c.start_timeout_s > 0.0, source, "start_timeout_s",
          "expected > 0 s, got " + std::to_string(c.start_timeout_s));
}

namespace {
void require_crtk(bool ok, const char* source, const std::string& key, const std::string& what) {
  if (!ok) throw core::ConfigError(std::string(source) + ": crtk." + key + ": " + what);
}
}  // namespace

void validate(const CrtkConfig& c, const char* source) {
  for (const auto& [key, ns] :
       {std::pair<const char*, const std::string&>{"namespace_right", c.namespace_right},
        {"namespace_left", c.namespace_left}}) {
    require_crtk(!ns.empty() && ns.front() == '/' && ns.back() != '/', source, key,
                 "expected an absolute ROS namespace without a trailing '/', got '" + ns + "'");
  }
  require_crtk(c.namespace_right != c.namespace_left, source, "namespace_left",
               "must differ from namespace_right ('" + c.namespace_right + "')");
  for (const auto& [key, t] : {std::pair<const char*, const std::string&>{"servo_cp", c.servo_cp},
                               {"jaw_servo_jp", c.jaw_servo_jp},
                               {"state_command", c.state_command},
                               {"measured_cp", c.measured_cp},
                               {"jaw_measured_js", c.jaw_measured_js},
                               {"operating_state", c.operating_state}}) {
    require_crtk(!t.empty() && t.front() != '/', source, key,
                 "expected a name relative to the arm's namespace, got '" + t + "'");
  }
  require_crtk(!c.jaw_joint.empty(), source, "jaw_joint", "is empty");
  require_crtk(std::isfinite(c.jaw_open_rad) && std::isfinite(c.jaw_closed_rad), source,
               "jaw_open_rad", "expected finite jaw positions");
  require_crtk(c.publish_rate_hz >= 1.0 && c.publish_rate_hz <= 1000.0, source, "publish_rate_hz",
               "expected [1, 1000] Hz, got " + std::to_string(c.publish_rate_hz));
  require_crtk(c.history_depth >= 1 && c.history_depth <= 1000, source, "history_depth",
               "expected 1..1000, got " + std::to_string(c.history_depth));
  require_crtk(c.feedback_timeout_s >= 0.002 && c.feedback_timeout_s <= 1.0, source,
               "feedback_timeout_s",
               "expected [0.002, 1] s, got " + std::to_string(c.feedback_timeout_s));
  require_crtk(c.frozen_command_m > 0.0 && c.frozen_command_m <= 0.01, source, "frozen_command_m",
               "expected (0, 0.01] m, got " + std::to_string(c.frozen_command_m));
  require_crtk(c.start_timeout_s > 0.0, source, "start_timeout_s",
               "expected > 0 s, got " + std::to_string(c.start_timeout_s));
}

std::string crtk_topic(const CrtkConfig& config, bool right, const std::string& relative) {
  return (right ? config.namespace_right : config.namespace_left) + "/" + relative;
}

std::string topic_for_side(const std::string& topic, bool right) {
  std::string out = topic;
  const std::string key = "<side>";
  for (std::size_t at = out.find(key); at != std::string::npos; at = out.find(key, at)) {
    out.replace(at, key.size(), right ? "right" : "left");
  }
  return out;
}

}  // namespace openmaster::follower
