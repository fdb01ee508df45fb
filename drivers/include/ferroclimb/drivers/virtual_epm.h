#pragma once
// VirtualEpm: one OpenGrab EPM v3 driver on DroneCAN, answering like the feet's electronics over a
// CanTransport. It takes uavcan.equipment.hardpoint.Command for its hardpoint id; a hold command
// runs a magnetisation cycle of MagnetParams::switch_on_s with pulses_for_full_force pulses spread
// over it (a hold command to a magnet that is on runs another cycle: more pulses), a release runs
// a demagnetisation cycle of switch_off_s. It broadcasts uavcan.equipment.hardpoint.Status every
// status_period_s and, when status_on_change, also whenever its state changes. It never switches
// itself: without commands the magnet keeps its state (as the real EPM does through power loss).

#include <cstdint>

#include "ferroclimb/core/robot_model.h"
#include "ferroclimb/drivers/can_transport.h"
#include "ferroclimb/drivers/clock.h"
#include "ferroclimb/drivers/hardware_interface.h"

namespace ferroclimb {

struct VirtualEpmParams {
  int node_id = 20;      ///< DroneCAN node id, 1..127
  int hardpoint_id = 0;  ///< which hardpoint Command it obeys, 0..255
  int priority = 16;     ///< of its Status transfers, 0..31
  bool status_on_change = true;
  MagnetState initial_state = MagnetState::kOff;  ///< kOff or kOn (the EPM keeps its state)
  MagnetParams magnet;
};

class VirtualEpm {
 public:
  /// Throws InputError on a parameter out of range. `transport` and `clock` must outlive it.
  VirtualEpm(CanTransport& transport, const Clock& clock, const VirtualEpmParams& params);

  /// Advances switching to clock.now_s(), obeys the commands that arrived, sends the status due.
  void tick();

  /// The next switching cycle ends in a fault instead of its target state.
  void failNextSwitch() { fail_next_switch_ = true; }
  void setSilent(bool silent) { silent_ = silent; }

  MagnetState state() const { return state_; }
  int pulses() const { return pulses_; }
  int commandsReceived() const { return commands_received_; }
  int statusesSent() const { return statuses_sent_; }

 private:
  void advance(double now_s);
  void startSwitch(bool on, double now_s);
  void sendStatus(double now_s);

  CanTransport& transport_;
  const Clock& clock_;
  VirtualEpmParams params_;
  MagnetState state_;
  int pulses_ = 0;
  int pulses_at_cycle_start_ = 0;
  double cycle_start_s_ = 0.0;
  bool fail_next_switch_ = false;
  bool silent_ = false;
  bool state_changed_ = false;
  double next_status_s_;
  std::uint8_t transfer_id_ = 0;
  int commands_received_ = 0;
  int statuses_sent_ = 0;
};

}  // namespace ferroclimb
