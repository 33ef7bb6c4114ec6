#pragma once
// Opens the CanBus a configured interface names, so the same device file selects SocketCAN or a
// USB-serial SLCAN adapter per bus:
//   interface: can0                          → SocketCanBus on can0
//   interface: slcan:/dev/ttyACM0@1000000    → an endpoint of the SLCAN port on /dev/ttyACM0
// Drivers that share one bus (the two MF4005 axes of a hand) get one endpoint each of the same
// port, as they get one socket each of the same SocketCAN interface.
//
//   CanBusOpener opener;                     // outlives every bus it opened
//   std::unique_ptr<CanBus> arm = opener.open(hand.arm_can, "arm-right");

#include <map>
#include <memory>
#include <string>

#include "devices/can_bus.hpp"
#include "devices/can_slcan.hpp"
#include "devices/can_socket.hpp"

namespace openmaster::devices {

class CanBusOpener {
 public:
  CanBusOpener() = default;
  CanBusOpener(const CanBusOpener&) = delete;
  CanBusOpener& operator=(const CanBusOpener&) = delete;

  // Setup. Throws what SocketCanBus or SlcanPort throw (naming the interface or the path), and
  // std::invalid_argument for a malformed slcan: name or two bitrates for one SLCAN path.
  std::unique_ptr<CanBus> open(const SocketCanConfig& config, const std::string& endpoint_name);

  // The SLCAN port on `path` once opened (nullptr otherwise).
  [[nodiscard]] const SlcanPort* slcan_port(const std::string& path) const;

 private:
  std::map<std::string, std::unique_ptr<SlcanPort>> ports_;
};

}  // namespace openmaster::devices
