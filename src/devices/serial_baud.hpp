#pragma once
// The termios speed constant of a serial baud rate (the rates USB-serial bridges use), for the
// serial drivers (grasp sensor, SLCAN adapter). USB CDC devices ignore it.

#include <termios.h>

#include <optional>

namespace openmaster::devices {

// nullopt for a rate termios has no constant for.
inline std::optional<speed_t> termios_baud(long baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    case 3000000:
      return B3000000;
    case 4000000:
      return B4000000;
    default:
      return std::nullopt;
  }
}

}  // namespace openmaster::devices
