#include "ferroclimb/sim/epm_model.h"

#include <algorithm>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {
namespace {

// Slack on switching durations so that a whole number of physics steps of a duration that is not
// exactly representable (0.18 s as 180 × 0.001 s) completes on the step it should.
constexpr double kTimeSlack_s = 1e-9;

}  // namespace

EpmModel::EpmModel(const MagnetParams& params) : params_(params) {
  if (!(params.switch_on_s > 0.0) || !(params.switch_off_s > 0.0)) {
    throw InputError("EpmModel: magnet switch_on_s and switch_off_s must be > 0");
  }
  if (params.pulses_for_full_force < 1) {
    throw InputError("EpmModel: magnet pulses_for_full_force must be >= 1");
  }
}

void EpmModel::command(MagnetCommand command) {
  if (command == MagnetCommand::kOn) wants_on_ = true;
  if (command == MagnetCommand::kOff) wants_on_ = false;
}

void EpmModel::startSwitchingOn() {
  state_ = MagnetState::kSwitchingOn;
  elapsed_s_ = 0.0;
  pulses_fired_ = 0;
  pulses_on_steel_ = 0;
}

void EpmModel::startSwitchingOff() {
  state_ = MagnetState::kSwitchingOff;
  elapsed_s_ = 0.0;
}

void EpmModel::advance(double dt_s, bool on_steel) {
  double left_s = std::max(0.0, dt_s);
  // Several switching events may fall into one interval when dt_s is long; handle them in order.
  for (int guard = 0; guard < 64; ++guard) {
    switch (state_) {
      case MagnetState::kOff:
        if (!wants_on_) return;
        startSwitchingOn();
        break;
      case MagnetState::kOn:
        if (wants_on_) return;
        startSwitchingOff();
        break;
      case MagnetState::kFault:
        return;
      case MagnetState::kSwitchingOn: {
        const double remaining_s = params_.switch_on_s - elapsed_s_;
        if (left_s + kTimeSlack_s < remaining_s) {
          elapsed_s_ += left_s;
          return;
        }
        left_s = std::max(0.0, left_s - remaining_s);
        ++pulses_fired_;
        if (on_steel) ++pulses_on_steel_;
        elapsed_s_ = 0.0;
        if (!wants_on_) {
          startSwitchingOff();
        } else if (pulses_fired_ >= params_.pulses_for_full_force) {
          state_ = MagnetState::kOn;
        }
        break;
      }
      case MagnetState::kSwitchingOff: {
        const double remaining_s = params_.switch_off_s - elapsed_s_;
        if (left_s + kTimeSlack_s < remaining_s) {
          elapsed_s_ += left_s;
          return;
        }
        left_s = std::max(0.0, left_s - remaining_s);
        finishSwitchingOff();
        break;
      }
    }
  }
}

void EpmModel::setFullyOn() {
  state_ = MagnetState::kOn;
  wants_on_ = true;
  elapsed_s_ = 0.0;
  pulses_fired_ = params_.pulses_for_full_force;
  pulses_on_steel_ = params_.pulses_for_full_force;
}

void EpmModel::setOff() {
  wants_on_ = false;
  finishSwitchingOff();
}

void EpmModel::finishSwitchingOff() {
  state_ = MagnetState::kOff;
  elapsed_s_ = 0.0;
  pulses_fired_ = 0;
  pulses_on_steel_ = 0;
}

double EpmModel::forceFraction() const {
  return std::min(1.0, static_cast<double>(pulses_on_steel_) / params_.pulses_for_full_force);
}

}  // namespace ferroclimb
