#include "ferroclimb/drivers/in_process_can_bus.h"

#include <algorithm>
#include <chrono>

#include "ferroclimb/core/errors.h"

namespace ferroclimb {

class InProcessCanBus::Endpoint : public CanTransport {
 public:
  Endpoint(InProcessCanBus* bus, std::string name, std::vector<CanFilter> filters, int capacity)
      : bus_(bus),
        name_(std::move(name)),
        filters_(std::move(filters)),
        queue_(static_cast<std::size_t>(capacity)) {}
  ~Endpoint() override { bus_->detach(this); }

  CanIo send(const CanFrame& frame) override { return bus_->send(this, frame); }
  CanIo receive(CanFrame* frame, double timeout_s) override {
    return bus_->receive(this, frame, timeout_s);
  }
  const char* name() const override { return name_.c_str(); }

  bool accepts(const CanFrame& frame) const {
    if (filters_.empty()) return true;
    for (const CanFilter& filter : filters_) {
      if (filter.matches(frame)) return true;
    }
    return false;
  }
  // Queue operations; the bus holds its mutex.
  bool push(const CanFrame& frame) {
    if (size_ == queue_.size()) return false;
    queue_[(head_ + size_) % queue_.size()] = frame;
    ++size_;
    return true;
  }
  bool pop(CanFrame* frame) {
    if (size_ == 0) return false;
    *frame = queue_[head_];
    head_ = (head_ + 1) % queue_.size();
    --size_;
    return true;
  }

 private:
  InProcessCanBus* bus_;
  std::string name_;
  std::vector<CanFilter> filters_;
  std::vector<CanFrame> queue_;
  std::size_t head_ = 0;
  std::size_t size_ = 0;
};

InProcessCanBus::InProcessCanBus(const Clock& clock, int in_flight_capacity)
    : clock_(clock), random_(faults_.seed) {
  if (in_flight_capacity < 1) {
    throw InputError("InProcessCanBus: in_flight_capacity must be at least 1, got " +
                     std::to_string(in_flight_capacity));
  }
  in_flight_.resize(static_cast<std::size_t>(in_flight_capacity));
  endpoints_.reserve(64);
}

InProcessCanBus::~InProcessCanBus() = default;

std::unique_ptr<CanTransport> InProcessCanBus::connect(const std::string& name,
                                                       std::vector<CanFilter> filters,
                                                       int queue_capacity) {
  if (queue_capacity < 1) {
    throw InputError("InProcessCanBus endpoint \"" + name +
                     "\": queue_capacity must be at least 1, got " +
                     std::to_string(queue_capacity));
  }
  auto endpoint = std::make_unique<Endpoint>(this, name, std::move(filters), queue_capacity);
  std::lock_guard<std::mutex> lock(mutex_);
  endpoints_.push_back(endpoint.get());
  return endpoint;
}

void InProcessCanBus::detach(const Endpoint* endpoint) {
  std::lock_guard<std::mutex> lock(mutex_);
  endpoints_.erase(std::remove(endpoints_.begin(), endpoints_.end(), endpoint), endpoints_.end());
  for (std::size_t i = 0; i < in_flight_size_; ++i) {
    InFlight& entry = in_flight_[(in_flight_head_ + i) % in_flight_.size()];
    if (entry.sender == endpoint) entry.sender = nullptr;
  }
}

void InProcessCanBus::setFaults(const CanFaultInjection& faults) {
  std::lock_guard<std::mutex> lock(mutex_);
  faults_ = faults;
  matched_since_faults_ = 0;
  random_.seed(faults.seed);
}

CanBusStatistics InProcessCanBus::statistics() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return statistics_;
}

void InProcessCanBus::deliverLocked(const Endpoint* sender, const CanFrame& frame) {
  for (Endpoint* endpoint : endpoints_) {
    if (endpoint == sender || !endpoint->accepts(frame)) continue;
    if (endpoint->push(frame)) {
      ++statistics_.delivered;
    } else {
      ++statistics_.overflowed;
    }
  }
}

void InProcessCanBus::releaseDueLocked(double now_s) {
  bool released = false;
  while (in_flight_size_ > 0 && in_flight_[in_flight_head_].due_s <= now_s) {
    const InFlight& entry = in_flight_[in_flight_head_];
    deliverLocked(entry.sender, entry.frame);
    in_flight_head_ = (in_flight_head_ + 1) % in_flight_.size();
    --in_flight_size_;
    released = true;
  }
  if (released) arrived_.notify_all();
}

CanIo InProcessCanBus::send(const Endpoint* sender, const CanFrame& frame) {
  if (!frame.valid()) return CanIo::kInvalidFrame;
  const double now_s = clock_.now_s();
  std::lock_guard<std::mutex> lock(mutex_);
  releaseDueLocked(now_s);
  ++statistics_.sent;
  CanFrame copy = frame;
  const bool matches = faults_.match_all || faults_.filter.matches(frame);
  if (matches) {
    const std::int64_t number = ++matched_since_faults_;
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    const bool drop_listed = faults_.drop_first > 0 && number >= faults_.drop_first &&
                             number < faults_.drop_first + faults_.drop_count;
    const bool drop_random =
        faults_.drop_fraction > 0.0 && uniform(random_) < faults_.drop_fraction;
    if (drop_listed || drop_random) {
      ++statistics_.dropped;
      return CanIo::kOk;  // the sender cannot tell: the frame is lost on the wire
    }
    if (faults_.corrupt_fraction > 0.0 && copy.dlc > 0 &&
        uniform(random_) < faults_.corrupt_fraction) {
      std::uniform_int_distribution<int> bit(0, 8 * copy.dlc - 1);
      const int b = bit(random_);
      copy.data[b / 8] ^= static_cast<std::uint8_t>(1u << (b % 8));
      ++statistics_.corrupted;
    }
    if (faults_.delay_s > 0.0) {
      if (in_flight_size_ == in_flight_.size()) {
        ++statistics_.overflowed;
        return CanIo::kQueueFull;
      }
      in_flight_[(in_flight_head_ + in_flight_size_) % in_flight_.size()] =
          InFlight{copy, now_s + faults_.delay_s, sender};
      ++in_flight_size_;
      ++statistics_.delayed;
      return CanIo::kOk;
    }
  }
  deliverLocked(sender, copy);
  arrived_.notify_all();
  return CanIo::kOk;
}

CanIo InProcessCanBus::receive(Endpoint* endpoint, CanFrame* frame, double timeout_s) {
  // The timeout is the waiting thread's real time; delayed frames fall due on the bus clock, which
  // is looked at again at least every millisecond while waiting.
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                            std::chrono::duration<double>(timeout_s > 0.0 ? timeout_s : 0.0));
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    releaseDueLocked(clock_.now_s());
    if (endpoint->pop(frame)) return CanIo::kOk;
    const auto now = std::chrono::steady_clock::now();
    if (timeout_s <= 0.0 || now >= deadline) return CanIo::kTimeout;
    const auto wake = std::min(deadline, now + std::chrono::milliseconds(1));
    arrived_.wait_until(lock, wake);
  }
}

}  // namespace ferroclimb
