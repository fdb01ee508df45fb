#pragma once
// CanTransport: what the drivers need from a CAN bus: send one classic frame without blocking,
// receive the next one with a timeout. Implemented by SocketCanTransport (Linux SocketCAN) and by
// the endpoints of InProcessCanBus (tests, virtual devices). Real-time: neither call allocates.

#include <cstdint>

#include "ferroclimb/drivers/can_frame.h"

namespace ferroclimb {

/// Outcome of one send() or receive().
enum class CanIo : std::uint8_t {
  kOk,            ///< sent, or a data frame received
  kTimeout,       ///< receive: nothing arrived in time
  kErrorFrame,    ///< receive: the controller reported an error frame (in *frame, error = true)
  kQueueFull,     ///< send: the transmit queue is full (bus off, no other node acknowledging)
  kInvalidFrame,  ///< send: the frame cannot go on a bus (CanFrame::valid() is false)
  kMalformed,     ///< receive: a record that is not a classic CAN frame was read and skipped
  kDown,          ///< the transport is closed or failed; see the transport for the reason
};
const char* toString(CanIo io);

class CanTransport {
 public:
  virtual ~CanTransport() = default;
  /// Queues `frame` for transmission. Never blocks.
  virtual CanIo send(const CanFrame& frame) = 0;
  /// Waits up to `timeout_s` for the next frame (0: only takes one that is already there).
  virtual CanIo receive(CanFrame* frame, double timeout_s) = 0;
  /// Interface or endpoint name, for messages.
  virtual const char* name() const = 0;
};

}  // namespace ferroclimb
