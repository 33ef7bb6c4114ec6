#include "devices/can_open.hpp"

#include <stdexcept>

namespace openmaster::devices {

std::unique_ptr<CanBus> CanBusOpener::open(const SocketCanConfig& config,
                                           const std::string& endpoint_name) {
  if (!is_slcan_interface(config.interface)) return std::make_unique<SocketCanBus>(config);
  const SlcanConfig sc = SlcanConfig::parse(config.interface);
  auto it = ports_.find(sc.path);
  if (it == ports_.end()) {
    it = ports_.emplace(sc.path, std::make_unique<SlcanPort>(sc)).first;
  } else if (it->second->config().bitrate != sc.bitrate) {
    throw std::invalid_argument("'" + config.interface + "': " + sc.path + " is already open at " +
                                std::to_string(it->second->config().bitrate) +
                                " bit/s (one bitrate per bus)");
  }
  return it->second->open_endpoint(endpoint_name);
}

const SlcanPort* CanBusOpener::slcan_port(const std::string& path) const {
  const auto it = ports_.find(path);
  return it == ports_.end() ? nullptr : it->second.get();
}

}  // namespace openmaster::devices
