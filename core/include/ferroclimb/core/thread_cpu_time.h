#pragma once
// The CPU time this thread has used: what a piece of the robot's compute costs on one core,
// whatever else the machine runs (the simulation's honest-time accounting, the benchmarks).

#include <ctime>

namespace ferroclimb {

/// CPU seconds used by the calling thread so far (CLOCK_THREAD_CPUTIME_ID).
inline double threadCpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace ferroclimb
