// CPU time of the calling thread: on a loaded machine it measures the work, not the wait, and
// it leaves out the other threads of the process (the image decoder beside the pipeline).
#pragma once

#include <ctime>

namespace hvio {

inline double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

}  // namespace hvio
