#pragma once
// InProcessCanBus: a CAN bus inside one process. Every endpoint is a CanTransport; a frame sent by
// one endpoint reaches every other endpoint whose filters accept it (broadcast, like a real bus;
// the sender does not hear itself). Faults can be injected for tests: drop the n-th matching frame
// or a seeded fraction of them, delay them, or flip a bit of their data. Thread-safe; send() and
// receive() do not allocate (queues are sized at connect()).

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include "ferroclimb/drivers/can_frame.h"
#include "ferroclimb/drivers/can_transport.h"
#include "ferroclimb/drivers/clock.h"

namespace ferroclimb {

/// Faults the bus applies to the frames that match `filter` (all frames if match_all).
struct CanFaultInjection {
  bool match_all = true;
  CanFilter filter;
  /// Drop matching frames number drop_first .. drop_first + drop_count - 1 (1-based, counted from
  /// when these faults were set); 0: none.
  int drop_first = 0;
  int drop_count = 1;
  /// Drop each matching frame with this probability (seeded, reproducible).
  double drop_fraction = 0.0;
  /// Flip one random data bit of each matching frame with this probability (frames without data
  /// are left alone).
  double corrupt_fraction = 0.0;
  /// Deliver matching frames this much later (bus clock); order among delayed frames is kept.
  double delay_s = 0.0;
  std::uint32_t seed = 1;
};

/// Counters of the bus since construction.
struct CanBusStatistics {
  std::uint64_t sent = 0;        ///< frames accepted from senders
  std::uint64_t dropped = 0;     ///< dropped by fault injection
  std::uint64_t corrupted = 0;   ///< altered by fault injection
  std::uint64_t delayed = 0;     ///< held back by fault injection
  std::uint64_t delivered = 0;   ///< copies placed in receive queues
  std::uint64_t overflowed = 0;  ///< copies lost because a receive queue was full
};

class InProcessCanBus {
 public:
  /// `clock` times the delayed frames; it must outlive the bus.
  explicit InProcessCanBus(const Clock& clock, int in_flight_capacity = 4096);
  ~InProcessCanBus();
  InProcessCanBus(const InProcessCanBus&) = delete;
  InProcessCanBus& operator=(const InProcessCanBus&) = delete;

  /// A new endpoint. It receives the frames that pass one of `filters` (all if empty) and holds up
  /// to `queue_capacity` of them; the bus must outlive it.
  std::unique_ptr<CanTransport> connect(const std::string& name,
                                        std::vector<CanFilter> filters = {},
                                        int queue_capacity = 1024);

  /// Replaces the injected faults (and restarts their frame count); CanFaultInjection{} for none.
  void setFaults(const CanFaultInjection& faults);
  void clearFaults() { setFaults(CanFaultInjection{}); }
  CanBusStatistics statistics() const;

 private:
  class Endpoint;
  struct InFlight {
    CanFrame frame;
    double due_s = 0.0;
    const Endpoint* sender = nullptr;
  };

  CanIo send(const Endpoint* sender, const CanFrame& frame);
  CanIo receive(Endpoint* endpoint, CanFrame* frame, double timeout_s);
  void detach(const Endpoint* endpoint);
  void deliverLocked(const Endpoint* sender, const CanFrame& frame);
  void releaseDueLocked(double now_s);

  const Clock& clock_;
  mutable std::mutex mutex_;
  std::condition_variable arrived_;
  std::vector<Endpoint*> endpoints_;
  std::vector<InFlight> in_flight_;  ///< ring buffer of delayed frames, in due order
  std::size_t in_flight_head_ = 0;
  std::size_t in_flight_size_ = 0;
  CanFaultInjection faults_;
  std::int64_t matched_since_faults_ = 0;
  std::mt19937 random_;
  CanBusStatistics statistics_;
};

}  // namespace ferroclimb
