// The builder's stages behind one interface. A stage has a stored name, the stages it depends
// on, a scope (per model, or global over the release), Run (do the work the release still
// lacks) and Verify (what is still missing). RunBuild (builder.h) runs the requested stages in
// registry order; nothing else knows a stage by name.
//
// Adding a stage: one file NAME_stage.cc defining `std::unique_ptr<Stage> MakeNameStage()`
// (per-model stages derive from PerModelStage in per_model_stage.h, which brings resume,
// rejects and ordered writes), plus one line in the list of stage_registry.cc. Its name is
// stored in the release (model_stages.stage, rejects.stage): never rename a stage.
//
// Stages are immutable after construction and shared; Run and Verify are called on one
// thread (the release's writer), and do their parallel work on the context's pool.
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "capgrasp/release/builder.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/thread_pool.h"

namespace capgrasp::release {

enum class StageScope {
  kPerModel,  // one row set and one model_stages mark per model
  kGlobal,    // one result for the whole release (the codebook)
};

// What a stage runs with: the build's options, the release (one writer: this thread), the
// build's one thread pool (jobs = its size), and the report it adds to.
struct StageContext {
  const BuildOptions& options;
  store::ReleaseStore& release;
  ThreadPool& pool;
  int jobs = 1;
  BuildReport& report;
};

class Stage {
 public:
  virtual ~Stage() = default;
  // The stored name ("render"): never rename.
  virtual std::string_view name() const = 0;
  // Stages whose results this one reads. For a per-model stage, a model is worked on only once
  // its per-model dependencies are done for it.
  virtual std::vector<std::string_view> depends_on() const = 0;
  virtual StageScope scope() const = 0;
  // Does the work the release lacks for this stage (a resumed build skips what is stored);
  // returns how many models (per model) or results (global) were added.
  virtual std::size_t Run(StageContext& context) const = 0;
  // One line per shortfall after a run ("stage grasps: 3 models not done ..."); empty when the
  // stage is complete. Models rejected at any stage are listed in the rejects, not here.
  virtual std::vector<std::string> Verify(StageContext& context) const = 0;
};

// Every stage, in pipeline order (the order RunBuild runs them in).
const std::vector<std::unique_ptr<Stage>>& Stages();
// The stage called `name`; throws Error(kInvalidInput) naming it when there is none.
const Stage& FindStage(std::string_view name);

}  // namespace capgrasp::release
