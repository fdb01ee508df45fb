#pragma once
// EpmModel: the switching behaviour of one electro-permanent magnet foot (OpenGrab EPM v3 with its
// driver), as a small state machine free of any physics engine. It turns magnet commands and
// "the face touches steel" into the state the driver reports and the fraction of the foot's holding
// force that the magnet gives.
//
// Behaviour (docs/SIMULATION.md):
// - A switch in progress always completes; a command only says which state is wanted next.
// - Switching on fires a cycle of MagnetParams::pulses_for_full_force magnetisation pulses, each
//   switch_on_s long, back to back (state kSwitchingOn), then reports kOn. A pulse counts towards
//   the force only if the face touches steel when the pulse completes; the force fraction is
//   (pulses counted) / pulses_for_full_force, so no force before the first pulse completes, half
//   the force after one counted pulse of two, full force after two.
// - Switching off takes switch_off_s (state kSwitchingOff) with the force unchanged, then the force
//   and both pulse counts drop to zero (kOff).
// - kOn while switching on or on is ignored (the driver does not know whether the face touched
//   steel): a magnet magnetised in the air is re-magnetised by switching it off and on again.

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

class EpmModel {
 public:
  explicit EpmModel(const MagnetParams& params = MagnetParams());

  /// The wanted state: kOn magnetises, kOff demagnetises, kKeep changes nothing.
  void command(MagnetCommand command);
  /// Advances the clock by dt_s (≥ 0). `on_steel`: the face touches a magnetic surface during this
  /// interval (a pulse completing in it counts).
  void advance(double dt_s, bool on_steel);

  /// Magnetised with every pulse counted, as after a completed switch-on on steel, no switch
  /// pending.
  void setFullyOn();
  /// Demagnetised and wanted off, no switch pending.
  void setOff();

  MagnetState state() const { return state_; }
  /// Whether the last command asked for the magnet on.
  bool wantsOn() const { return wants_on_; }
  /// Pulses fired in the current switch-on cycle (what the driver reports).
  int pulsesFired() const { return pulses_fired_; }
  /// Pulses of the current cycle that completed with the face on steel.
  int pulsesOnSteel() const { return pulses_on_steel_; }
  /// Fraction 0..1 of the foot's holding force (MagnetParams::normal_hold_N on clean flat steel)
  /// the magnet gives now.
  double forceFraction() const;
  /// Time spent in the current switching step (pulse or demagnetisation), 0 when not switching.
  double switchElapsed_s() const { return elapsed_s_; }

 private:
  void startSwitchingOn();
  void startSwitchingOff();
  void finishSwitchingOff();

  MagnetParams params_;
  MagnetState state_ = MagnetState::kOff;
  bool wants_on_ = false;
  double elapsed_s_ = 0.0;
  int pulses_fired_ = 0;
  int pulses_on_steel_ = 0;
};

}  // namespace ferroclimb
