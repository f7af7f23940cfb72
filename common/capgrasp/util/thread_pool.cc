#include "capgrasp/util/thread_pool.h"

#include <algorithm>
#include <atomic>
#include <exception>

#include "capgrasp/util/parallel.h"

namespace capgrasp {

struct ThreadPool::Loop {
  std::size_t n = 0;
  const std::function<void(std::size_t, int)>* body = nullptr;  // the caller's, valid while
                                                                // an index is left
  int max_participants = 1;
  int joined = 1;  // under the pool's mutex; the caller is participant 0
  std::atomic<std::size_t> next{0};
  std::atomic<int> active{0};
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::exception_ptr error;

  // Takes indices until none is left. `active` is raised before the first index is taken,
  // so the caller, which waits for active == 0 after the last index was taken, never returns
  // while this participant still runs the body.
  void Work(int worker) {
    active.fetch_add(1);
    for (;;) {
      if (failed.load(std::memory_order_relaxed)) break;
      const std::size_t i = next.fetch_add(1);
      if (i >= n) break;
      try {
        (*body)(i, worker);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
    if (active.fetch_sub(1) == 1) active.notify_all();
  }
};

ThreadPool::ThreadPool(int threads) : size_(threads > 0 ? threads : HardwareJobs()) {
  workers_.reserve(static_cast<std::size_t>(size_ - 1));
  for (int w = 1; w < size_; ++w) workers_.emplace_back([this] { WorkerMain(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::WorkerMain() {
  for (;;) {
    std::shared_ptr<Loop> loop;
    int worker = 0;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping
      loop = queue_.front();
      worker = loop->joined++;
      if (loop->joined >= loop->max_participants) queue_.pop_front();
    }
    loop->Work(worker);
  }
}

void ThreadPool::ParallelForWorker(std::size_t n,
                                   const std::function<void(std::size_t, int)>& body) {
  if (n == 0) return;
  const int participants = static_cast<int>(std::min<std::size_t>(size_, n));
  if (participants == 1) {
    for (std::size_t i = 0; i < n; ++i) body(i, 0);
    return;
  }
  auto loop = std::make_shared<Loop>();
  loop->n = n;
  loop->body = &body;
  loop->max_participants = participants;
  {
    std::lock_guard lock(mutex_);
    queue_.push_back(loop);
  }
  if (participants - 1 >= static_cast<int>(workers_.size()))
    wake_.notify_all();
  else
    for (int k = 1; k < participants; ++k) wake_.notify_one();
  loop->Work(0);
  {
    // Every index is taken: late workers need not join.
    std::lock_guard lock(mutex_);
    if (auto it = std::find(queue_.begin(), queue_.end(), loop); it != queue_.end())
      queue_.erase(it);
  }
  for (int a = loop->active.load(); a != 0; a = loop->active.load()) loop->active.wait(a);
  if (loop->error) std::rethrow_exception(loop->error);
}

void ThreadPool::ParallelFor(std::size_t n, const std::function<void(std::size_t)>& body) {
  ParallelForWorker(n, [&](std::size_t i, int) { body(i); });
}

}  // namespace capgrasp
