// Parallel loops over an index range on a fixed number of threads (no global pool: each call
// owns its threads, so callers choose --jobs). An exception thrown by the body is captured
// and rethrown on the calling thread after all workers stop; it never escapes a worker.
#pragma once

#include <cstddef>
#include <functional>

namespace capgrasp {

// Number of hardware threads, at least 1.
int HardwareJobs();

// Calls body(i) for every i in [0, n) on `jobs` threads (jobs <= 0: HardwareJobs()).
// Indices are handed out dynamically, so uneven work balances. Rethrows the first exception.
void ParallelFor(std::size_t n, int jobs, const std::function<void(std::size_t)>& body);

// Like ParallelFor, but body also gets the worker number in [0, jobs), for per-thread scratch.
void ParallelForWorker(std::size_t n,
                       int jobs,
                       const std::function<void(std::size_t index, int worker)>& body);

}  // namespace capgrasp
