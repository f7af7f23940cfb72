// The shared runner of per-model stages: which models a stage still has to do, the work on
// the build's pool with reads and writes on the calling thread (the release's one connection),
// a failure rejecting only its model, and the completeness check. Used by every per-model
// stage's Run and Verify; called on the writer thread only.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "capgrasp/release/stage.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/thread_pool.h"

namespace capgrasp::release {

double SecondsSince(std::chrono::steady_clock::time_point start);

// A model's 60 view directions as rendered (a rotated lattice differs per model), by view
// index. Throws Error(kDatabase) naming the model when it has not exactly 60.
std::vector<Eigen::Vector3d> StoredViewDirections(store::ReleaseStore& release, std::int64_t id);

// For stages that read every model's bags (neighbours, priors): throws Error(kInvalidInput)
// "STAGE: model N has no bags yet; ..." for a model neither bagged nor rejected.
void RequireEveryModelBagged(StageContext& context, const Stage& stage);

// Models (ids ascending) that still lack `stage`: not done, not rejected at this stage before
// (a rerun does not retry a reject), done with each of its per-model dependencies, and of the
// build's shard when it has one.
std::vector<std::int64_t> ModelsToDo(StageContext& context, const Stage& stage);

// The per-model Verify: models (of the build's shard, when it has one) neither done nor
// rejected, as one line.
std::vector<std::string> VerifyPerModel(StageContext& context, const Stage& stage);

// Runs work() on `pool` over batches, calling commit() on this thread in index order,
// so the release's rows come out in the same order whatever the thread timing.
template <typename Out>
void OrderedBatches(std::size_t n,
                    ThreadPool& pool,
                    const std::function<Out(std::size_t)>& work,
                    const std::function<void(std::size_t, Out&)>& commit) {
  const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * pool.size()));
  for (std::size_t begin = 0; begin < n; begin += batch) {
    const std::size_t end = std::min(n, begin + batch);
    std::vector<Out> results(end - begin);
    pool.ParallelFor(end - begin, [&](std::size_t k) { results[k] = work(begin + k); });
    for (std::size_t k = 0; k < results.size(); ++k) commit(begin + k, results[k]);
  }
}

// A per-model stage over `ids` (ascending): load(id) reads a model's inputs on this thread,
// work(inputs) runs on the pool, and store(id, output, seconds) writes on this thread in id
// order. Streaming, not batch by batch: a participant that finishes a model takes the next one
// while a longer one still runs (batches of 4 waited for their slowest model: 6-10% of the
// grasps and neighbours stages' wall on YCB). This thread (participant 0) loads and commits
// between its own models, loading up to `window` models past the first one not yet stored, so
// memory stays bounded; once every model is taken it loads the rest and stores the results as
// they come. An exception from work() rejects that model for the stage with its
// message; the other models go on. Returns how many were stored.
template <typename Input, typename Output>
std::size_t RunPerModel(StageContext& context,
                        const Stage& stage,
                        const std::vector<std::int64_t>& ids,
                        const std::function<Input(std::int64_t)>& load,
                        const std::function<Output(const Input&)>& work,
                        const std::function<void(std::int64_t, Output&, double)>& store) {
  struct Result {
    Output output;
    double seconds = 0;
    std::string error;
  };
  const std::string name(stage.name());
  Progress progress(name, ids.size(), context.options.quiet);
  const std::size_t n = ids.size();
  const std::size_t window = static_cast<std::size_t>(std::max(8, 4 * context.jobs));
  std::vector<std::optional<Input>> inputs(n);
  std::vector<std::optional<Result>> results(n);
  std::mutex mutex;
  std::condition_variable changed;
  std::size_t loaded = 0;     // inputs[0, loaded) were loaded (under mutex)
  std::size_t committed = 0;  // results[0, committed) were stored (this thread only)
  bool stopped = false;       // this thread failed: the others give up (under mutex)
  std::size_t done = 0;
  // This thread's duties: store the finished results in id order, then load ahead.
  auto commit_ready = [&] {
    for (;;) {
      std::optional<Result> r;
      {
        std::lock_guard lock(mutex);
        if (committed >= n || !results[committed]) return;
        r = std::move(results[committed]);
        results[committed].reset();
      }
      const auto id = ids[committed];
      if (r->error.empty()) {
        store(id, r->output, r->seconds);
        ++done;
      } else {
        const auto m = context.release.Model(id);
        context.release.InsertReject({m.source_path, m.name, name, r->error});
      }
      ++committed;
      progress.Advance();
    }
  };
  auto load_until = [&](std::size_t k) {  // loads through index k and up to the window
    for (;;) {
      std::size_t next = 0;
      {
        std::lock_guard lock(mutex);
        next = loaded;
      }
      if (next >= n || (next > k && next >= committed + window)) return;
      inputs[next].emplace(load(ids[next]));
      {
        std::lock_guard lock(mutex);
        loaded = next + 1;
      }
      changed.notify_all();
    }
  };
  auto writer = [&](auto&& duty) {
    try {
      duty();
    } catch (...) {
      {
        std::lock_guard lock(mutex);
        stopped = true;
      }
      changed.notify_all();
      throw;
    }
  };
  // Each participant takes models from `next` until none is left. Only this thread loads, so it
  // cannot simply leave when the models run out: the others' last models may still wait for
  // their inputs (at most one each), and their results for storing.
  std::atomic<std::size_t> next{0};
  auto run = [&](int participant) {
    for (;;) {
      const std::size_t k = next.fetch_add(1);
      if (k >= n) break;
      if (participant == 0) {
        writer([&] {
          commit_ready();
          load_until(k);
        });
      } else {
        std::unique_lock lock(mutex);
        changed.wait(lock, [&] { return stopped || loaded > k; });
        if (stopped) return;
      }
      const auto t0 = std::chrono::steady_clock::now();
      Result r;
      try {
        r.output = work(*inputs[k]);
      } catch (const std::exception& e) {
        r.error = e.what();
      }
      r.seconds = SecondsSince(t0);
      inputs[k].reset();  // free the input
      {
        std::lock_guard lock(mutex);
        results[k] = std::move(r);
      }
      changed.notify_all();
      if (participant == 0) writer(commit_ready);
    }
    if (participant != 0) return;
    writer([&] {
      load_until(n - 1);  // every model is taken: the inputs the others still wait for
      for (;;) {
        commit_ready();
        if (committed >= n) return;
        std::unique_lock lock(mutex);
        changed.wait(lock, [&] { return results[committed].has_value(); });
      }
    });
  };
  context.pool.ParallelForWorker(static_cast<std::size_t>(context.pool.size()),
                                 [&](std::size_t, int participant) { run(participant); });
  progress.Finish();
  return done;
}

// RunPerModel over ModelsToDo(context, stage).
template <typename Input, typename Output>
std::size_t RunPerModel(StageContext& context,
                        const Stage& stage,
                        const std::function<Input(std::int64_t)>& load,
                        const std::function<Output(const Input&)>& work,
                        const std::function<void(std::int64_t, Output&, double)>& store) {
  return RunPerModel<Input, Output>(context, stage, ModelsToDo(context, stage), load, work, store);
}

// Base of the per-model stages: scope and Verify are shared.
class PerModelStage : public Stage {
 public:
  StageScope scope() const final { return StageScope::kPerModel; }
  std::vector<std::string> Verify(StageContext& context) const override {
    return VerifyPerModel(context, *this);
  }
};

}  // namespace capgrasp::release
