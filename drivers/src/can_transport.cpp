#include "ferroclimb/drivers/can_transport.h"

namespace ferroclimb {

const char* toString(CanIo io) {
  switch (io) {
    case CanIo::kOk:
      return "ok";
    case CanIo::kTimeout:
      return "timeout";
    case CanIo::kErrorFrame:
      return "error_frame";
    case CanIo::kQueueFull:
      return "queue_full";
    case CanIo::kInvalidFrame:
      return "invalid_frame";
    case CanIo::kMalformed:
      return "malformed";
    case CanIo::kDown:
      return "down";
  }
  return "unknown";
}

}  // namespace ferroclimb
