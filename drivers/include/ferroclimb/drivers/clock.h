#pragma once
// Clock: the time base of the CAN backend and the virtual devices. SteadyClock is the monotonic
// time of the machine (hardware); ManualClock is set by its owner (tests, simulation lock-step).

#include <atomic>
#include <chrono>

namespace ferroclimb {

class Clock {
 public:
  virtual ~Clock() = default;
  /// Seconds since an arbitrary fixed origin; never decreases.
  virtual double now_s() const = 0;
};

/// std::chrono::steady_clock, counted from the clock's construction.
class SteadyClock : public Clock {
 public:
  SteadyClock() : origin_(std::chrono::steady_clock::now()) {}
  double now_s() const override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - origin_).count();
  }

 private:
  std::chrono::steady_clock::time_point origin_;
};

/// Time that moves only when advance() or set() is called; safe to read from other threads.
class ManualClock : public Clock {
 public:
  explicit ManualClock(double start_s = 0.0) : now_s_(start_s) {}
  double now_s() const override { return now_s_.load(); }
  void advance(double dt_s) { now_s_.store(now_s_.load() + dt_s); }
  void set(double now_s) { now_s_.store(now_s); }

 private:
  std::atomic<double> now_s_;
};

}  // namespace ferroclimb
