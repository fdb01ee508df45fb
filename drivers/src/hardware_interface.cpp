#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

const char* toString(MagnetState state) {
  switch (state) {
    case MagnetState::kOff:
      return "off";
    case MagnetState::kSwitchingOn:
      return "switching_on";
    case MagnetState::kOn:
      return "on";
    case MagnetState::kSwitchingOff:
      return "switching_off";
    case MagnetState::kFault:
      return "fault";
  }
  return "unknown";
}

const char* toString(HardwareFault fault) {
  switch (fault) {
    case HardwareFault::kNone:
      return "none";
    case HardwareFault::kBusTimeout:
      return "bus_timeout";
    case HardwareFault::kLostFrame:
      return "lost_frame";
    case HardwareFault::kDeviceError:
      return "device_error";
    case HardwareFault::kMagnetFault:
      return "magnet_fault";
    case HardwareFault::kNotConnected:
      return "not_connected";
    case HardwareFault::kCommandRefused:
      return "command_refused";
  }
  return "unknown";
}

const char* toString(HardwareDeviceKind kind) {
  switch (kind) {
    case HardwareDeviceKind::kBus:
      return "bus";
    case HardwareDeviceKind::kJoint:
      return "joint";
    case HardwareDeviceKind::kMagnet:
      return "magnet";
  }
  return "unknown";
}

}  // namespace ferroclimb
