#include "live/live_commands.hpp"

#include <nlohmann/json.hpp>

#include <cmath>

namespace openmaster::live {

namespace {
constexpr double kMaxStepM = 0.05;  // largest accepted handle displacement per message, m

bool number(const nlohmann::json& j, const char* key, double& out, std::string& error) {
  if (!j.contains(key)) return true;  // optional: keeps the default
  if (!j[key].is_number()) {
    error = std::string("'") + key + "' must be a number";
    return false;
  }
  out = j[key].get<double>();
  if (!std::isfinite(out)) {
    error = std::string("'") + key + "' must be finite";
    return false;
  }
  return true;
}
}  // namespace

LiveCommandResult parse_live_command(std::string_view topic, std::span<const uint8_t> payload) {
  LiveCommandResult r;
  const auto j = nlohmann::json::parse(payload.begin(), payload.end(), nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    r.error = "payload is not a JSON object";
    return r;
  }
  if (!j.contains("cmd") || !j["cmd"].is_string()) {
    r.error = "missing string 'cmd'";
    return r;
  }
  const std::string cmd = j["cmd"].get<std::string>();
  const std::string side =
      j.contains("side") && j["side"].is_string() ? j["side"].get<std::string>() : "";
  LiveCommand& c = r.command;
  const bool control = topic == kLiveControlTopic;
  const bool hands_on = topic == kLiveHandsOnTopic;
  if (!control && !hands_on) {
    r.error = "topic '" + std::string(topic) + "' carries no commands";
    return r;
  }
  if (side == "right") {
    c.side = LiveSide::kRight;
  } else if (side == "left") {
    c.side = LiveSide::kLeft;
  } else if (side == "both" && control) {
    c.side = LiveSide::kBoth;
  } else {
    r.error = "'side' must be right or left" + std::string(control ? " (or both)" : "") +
              ", got '" + side + "'";
    return r;
  }
  if (hands_on) {
    if (cmd != "hand") {
      r.error = "expected cmd 'hand' on " + std::string(kLiveHandsOnTopic) + ", got '" + cmd + "'";
      return r;
    }
    c.kind = LiveCommandKind::kHand;
    if (!number(j, "dx", c.dx_m, r.error) || !number(j, "dy", c.dy_m, r.error) ||
        !number(j, "dz", c.dz_m, r.error) || !number(j, "twist", c.twist, r.error) ||
        !number(j, "yaw", c.yaw, r.error) || !number(j, "grasp", c.grasp, r.error)) {
      return r;
    }
    if (j.contains("clutch")) {
      if (!j["clutch"].is_boolean()) {
        r.error = "'clutch' must be true or false";
        return r;
      }
      c.clutch = j["clutch"].get<bool>();
    }
    if (std::abs(c.dx_m) > kMaxStepM || std::abs(c.dy_m) > kMaxStepM ||
        std::abs(c.dz_m) > kMaxStepM) {
      r.error = "handle step above 0.05 m in one message";
      return r;
    }
    if (std::abs(c.twist) > 1.0) {
      r.error = "'twist' outside [-1, 1]";
      return r;
    }
    if (std::abs(c.yaw) > 1.0) {
      r.error = "'yaw' outside [-1, 1]";
      return r;
    }
    if (c.grasp < 0.0 || c.grasp > 1.0) {
      r.error = "'grasp' outside [0, 1]";
      return r;
    }
    r.ok = true;
    return r;
  }
  if (cmd == "engage") {
    c.kind = LiveCommandKind::kEngage;
  } else if (cmd == "release") {
    c.kind = LiveCommandKind::kRelease;
  } else if (cmd == "disable") {
    c.kind = LiveCommandKind::kDisable;
  } else if (cmd == "estop") {
    c.kind = LiveCommandKind::kEstop;
  } else if (cmd == "scale") {
    c.kind = LiveCommandKind::kScale;
    if (!j.contains("value")) {
      r.error = "'scale' needs 'value'";
      return r;
    }
    if (!number(j, "value", c.value, r.error)) return r;
    if (!(c.value > 0.0 && c.value <= 1.0)) {
      r.error = "'value' (scale) outside (0, 1]";
      return r;
    }
  } else {
    r.error = "unknown cmd '" + cmd + "' (engage, release, disable, estop, scale)";
    return r;
  }
  r.ok = true;
  return r;
}

const char* live_command_name(LiveCommandKind kind) {
  switch (kind) {
    case LiveCommandKind::kEngage:
      return "engage";
    case LiveCommandKind::kRelease:
      return "release";
    case LiveCommandKind::kDisable:
      return "disable";
    case LiveCommandKind::kEstop:
      return "estop";
    case LiveCommandKind::kScale:
      return "scale";
    case LiveCommandKind::kHand:
      return "hand";
  }
  return "?";
}

}  // namespace openmaster::live
