// The shared runner of per-model stages: which models a stage still has to do, the work on
// the build's pool with reads and writes on the calling thread (the release's one connection),
// a failure rejecting only its model, and the completeness check. Used by every per-model
// stage's Run and Verify; called on the writer thread only.
#pragma once

#include <chrono>
#include <cstdint>
#include <exception>
#include <functional>
#include <string>
#include <vector>

#include "capgrasp/release/stage.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/thread_pool.h"

namespace capgrasp::release {

double SecondsSince(std::chrono::steady_clock::time_point start);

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

// A per-model stage over `ids` (ascending), a batch at a time: load(id) reads a model's inputs on
// this thread, work(inputs) runs on the pool, and store(id, output, seconds) writes on
// this thread in id order. An exception from work() rejects that model for the stage with its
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
  std::size_t done = 0;
  const int jobs = context.jobs;
  const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * jobs));
  for (std::size_t begin = 0; begin < ids.size(); begin += batch) {
    const std::size_t end = std::min(ids.size(), begin + batch);
    std::vector<Input> inputs;
    for (std::size_t i = begin; i < end; ++i) inputs.push_back(load(ids[i]));
    OrderedBatches<Result>(
        end - begin,
        context.pool,
        [&](std::size_t k) {
          const auto t0 = std::chrono::steady_clock::now();
          Result r;
          try {
            r.output = work(inputs[k]);
          } catch (const std::exception& e) {
            r.error = e.what();
          }
          r.seconds = SecondsSince(t0);
          return r;
        },
        [&](std::size_t k, Result& r) {
          const auto id = ids[begin + k];
          if (r.error.empty()) {
            store(id, r.output, r.seconds);
            ++done;
          } else {
            const auto m = context.release.Model(id);
            context.release.InsertReject({m.source_path, m.name, name, r.error});
          }
          r = Result{};  // free the output
          progress.Advance();
        });
  }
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
