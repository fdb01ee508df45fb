#include "ferroclimb/closed_loop/sim_run.h"

namespace ferroclimb {

const char* toString(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kMpc:
      return "mpc";
    case ControllerKind::kIk:
      return "ik";
  }
  return "unknown";
}

}  // namespace ferroclimb
