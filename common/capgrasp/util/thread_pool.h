// One set of worker threads, made once by the caller that owns the work (the builder, the
// server, an evaluation) and passed to every parallel loop, so no loop starts threads of its
// own (a server must not start threads per request; affinity propagation ran two loops per
// iteration).
//
// ParallelFor runs body(i) for every i in [0, n): the calling thread takes part, indices are
// handed out dynamically (uneven work balances), and the call returns once every index is done.
// An exception thrown by the body stops the loop handing out indices and is rethrown on the
// calling thread after every participant has stopped; it never escapes a worker.
//
// Thread-safe: any number of threads may run loops on one pool at once, and a body may run a
// loop on the same pool (the waiting caller works its own loop, so nesting cannot deadlock).
// The pool must outlive every loop run on it.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace capgrasp {

class ThreadPool {
 public:
  // `threads` participants per loop, the caller included (threads - 1 workers are started);
  // <= 0: HardwareJobs().
  explicit ThreadPool(int threads);
  ~ThreadPool();  // joins the workers
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  // Participants of a loop (workers + the caller), >= 1.
  int size() const { return size_; }

  void ParallelFor(std::size_t n, const std::function<void(std::size_t)>& body);
  // Like ParallelFor, but body also gets its participant's number in [0, size()), distinct
  // among the participants of one loop, for per-participant scratch.
  void ParallelForWorker(std::size_t n,
                         const std::function<void(std::size_t index, int worker)>& body);

 private:
  struct Loop;
  void WorkerMain();

  int size_ = 1;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::shared_ptr<Loop>> queue_;  // loops that still take participants
  bool stop_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace capgrasp
