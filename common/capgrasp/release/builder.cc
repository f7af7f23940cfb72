#include "capgrasp/release/builder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "capgrasp/geometry/scales.h"
#include "capgrasp/release/inputs.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/release/sources.h"
#include "capgrasp/store/release_meta.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/strings.h"
#include "capgrasp/views/contact_sheet.h"
#include "capgrasp/views/model_views.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {
namespace fs = std::filesystem;
namespace {

std::string SafeFileName(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  return s;
}

void DumpViews(store::ReleaseStore& release, const fs::path& dir) {
  for (const auto& model : release.Models()) {
    const auto views = release.Views(model.model_id);
    if (views.empty()) continue;
    const fs::path sub = dir / (std::to_string(model.model_id) + "_" + SafeFileName(model.name));
    fs::create_directories(sub);
    std::vector<ModelView> images;
    for (const auto& v : views) {
      cv::Mat img = cv::imdecode(v.image_png, cv::IMREAD_UNCHANGED);
      if (img.empty())
        ThrowDatabase("view " + std::to_string(v.view_index) + " of model " +
                      std::to_string(model.model_id) + " holds an undecodable PNG");
      char name[32];
      std::snprintf(name, sizeof name, "view_%02d.png", v.view_index);
      WritePng8(sub / name, img);
      ModelView mv;
      mv.index = v.view_index;
      mv.image8 = img;
      images.push_back(std::move(mv));
    }
    WritePng8(sub / "contact_sheet.png", MakeContactSheet(images));
  }
}

}  // namespace

std::vector<std::string> AllStages() {
  std::vector<std::string> names;
  for (const auto& stage : Stages()) names.emplace_back(stage->name());
  return names;
}

std::vector<std::string> ParseStages(const std::string& text) {
  const auto items = SplitString(text, ',');
  if (items.size() == 1 && items[0] == "all") return AllStages();
  std::vector<std::string> out;
  for (const auto& s : items) {
    FindStage(s);  // throws naming an unknown stage
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  }
  if (out.empty()) ThrowInvalid("stages: empty list");
  // Pipeline order, whatever order they were given in.
  std::vector<std::string> ordered;
  for (const auto& s : AllStages())
    if (std::find(out.begin(), out.end(), s) != out.end()) ordered.push_back(s);
  return ordered;
}

store::ReleaseParameters ReleaseParametersFor(const BuildOptions& options) {
  store::ReleaseParameters p;
  p.scales = options.scales;
  p.view_resolution = options.view_resolution;
  p.views = kNumViews;
  p.toy_reference_radius_m = kToyReferenceRadiusM;
  p.distance_factor = ModelViewOptions{}.distance_factor;
  p.directory_units = options.directory_units;
  if (options.classes) {
    // By canonical path and content, so another spelling of the same file resumes.
    const auto file = nlohmann::json::parse(DescribeFileJson(*options.classes));
    p.classes = store::ClassesFile{file.at("path").get<std::string>(),
                                   file.at("sha256").get<std::string>()};
  }
  p.framing = options.framing;
  p.view_rotation_seed = options.view_rotation_seed;
  p.db_views = std::string(DbViewsName(options.db_views));
  p.canonical = CanonicalViewOptions{.size = options.view_resolution};
  p.sift = options.sift;
  p.codebook = options.codebook;
  p.grasps = {.hand = options.hand,
              .mu = options.mu,
              .grasps_per_instance = options.grasps_per_instance,
              .seed = options.grasp_seed,
              .trials = options.grasp_trials,
              .enough_candidates = options.grasp_enough_candidates};
  p.neighbours.count = options.neighbours.count;
  p.neighbours.omega_sr = options.neighbours.omega_sr;
  p.neighbours.distance = NeighbourDistanceName(options.neighbours.distance);
  p.crosstests.neighbours = options.crosstest_neighbours;
  p.crosstests.backoff_m = options.transfer.backoff_m;
  p.crosstests.max_travel_m = options.transfer.max_travel_m;
  p.crosstests.approach_gap_m = options.transfer.approach_gap_m;
  p.crosstests.analysis = std::string(GraspAnalysisName(options.crosstest_analysis));
  p.priors.omegas.clear();
  for (SolidAngle o : options.priors.omegas) p.priors.omegas.emplace_back(SolidAngleName(o));
  p.priors.centres = options.priors.centres;
  p.priors.top_k = options.priors.top_k;
  return p;
}

std::string ParametersJson(const BuildOptions& options) {
  return ReleaseParametersFor(options).ToJson();
}

std::string BuildReport::Text() const {
  std::ostringstream s;
  s << "release: " << models_in_release << " models (" << models_added << " added this run), "
    << rejects.size() << " rejected";
  if (ignored_files) s << ", " << ignored_files << " non-mesh files ignored";
  s << "\n";
  for (const auto& t : timings) {
    char line[160];
    std::snprintf(line,
                  sizeof line,
                  "  stage %-8s %6zu models  %8.1f s\n",
                  t.stage.c_str(),
                  t.models_done,
                  t.seconds);
    s << line;
  }
  if (!rejects.empty()) {
    s << "rejected inputs:\n";
    for (const auto& r : rejects) s << "  [" << r.stage << "] " << r.reason << "\n";
  }
  s << (complete ? "release complete\n" : "release INCOMPLETE\n");
  for (const auto& why : incomplete_reasons) s << "  " << why << "\n";
  return s.str();
}

void BuildOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& value, const std::string& want) {
    ThrowInvalid("BuildOptions." + field + " = " + value + ": must be " + want);
  };
  auto num = [](double v) {
    std::ostringstream os;
    os << v;
    return os.str();
  };
  if (out.empty()) bad("out", "\"\"", "a file path");
  if (stages.empty()) bad("stages", "[]", "at least one stage");
  if (inputs.empty() && stages.front() == "ingest")
    bad("inputs", "[]", "at least one input when the ingest stage runs");
  if (view_resolution < 16 || view_resolution > 4096)
    bad("view_resolution", std::to_string(view_resolution), "in [16, 4096]");
  if (scales.empty()) bad("scales", "[]", "at least one scale");
  for (double v : scales)
    if (!(v > 0 && v <= 100)) bad("scales", num(v), "in (0, 100] each");
  if (grasps_per_instance < 1)
    bad("grasps_per_instance", std::to_string(grasps_per_instance), ">= 1");
  if (!(mu >= 0) || !std::isfinite(mu)) bad("mu", num(mu), ">= 0");
  if (grasp_trials < 1) bad("grasp_trials", std::to_string(grasp_trials), ">= 1");
  if (grasp_enough_candidates < 0 ||
      (grasp_enough_candidates > 0 && grasp_enough_candidates < grasps_per_instance))
    bad("grasp_enough_candidates",
        std::to_string(grasp_enough_candidates),
        "0 or >= grasps_per_instance");
  if (crosstest_neighbours < 1)
    bad("crosstest_neighbours", std::to_string(crosstest_neighbours), ">= 1");
  if (!(transfer.backoff_m <= 1)) bad("transfer.backoff_m", num(transfer.backoff_m), "in [0, 1]");
  if (hand.empty()) bad("hand", "\"\"", "a hand name");
  if (shard && (shard->count < 1 || shard->index < 0 || shard->index >= shard->count))
    bad("shard",
        std::to_string(shard->index) + "/" + std::to_string(shard->count),
        "k/K with 0 <= k < K");
  sift.Validate();
  codebook.Validate();
  neighbours.Validate();
  transfer.Validate();
  priors.Validate();
}

void PriorOptions::Validate() const {
  auto bad = [](const std::string& field, const std::string& value, const std::string& must) {
    ThrowInvalid("PriorOptions." + field + " = " + value + ": must be " + must);
  };
  if (omegas.empty()) bad("omegas", "[]", "at least one solid angle");
  for (std::size_t i = 0; i < omegas.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (omegas[i] == omegas[j])
        bad("omegas", std::string(SolidAngleName(omegas[i])), "each solid angle once");
  if (centres < 1 || centres > 6) bad("centres", std::to_string(centres), "in [1, 6]");
  if (top_k < 1 || top_k > 200) bad("top_k", std::to_string(top_k), "in [1, 200]");
}

BuildReport RunBuild(const BuildOptions& options) {
  options.Validate();
  const int jobs = options.jobs > 0 ? options.jobs : HardwareJobs();
  BuildReport report;

  auto release = store::ReleaseStore::OpenForWriting(options.out);
  nlohmann::json sources = nlohmann::json::array();
  for (const auto& p : options.inputs) sources.push_back(fs::weakly_canonical(p).string());
  release.InitRelease(ParametersJson(options), sources.dump());
  {
    SourceOptions so;
    so.directory_units = options.directory_units;
    so.classes = options.classes;
    store::RecordInputs(
        release.db(),
        options.inputs_json ? *options.inputs_json : DescribeInputsJson(options.inputs, so),
        HardwareJobs(),
        jobs);
  }
  std::vector<Eigen::Vector3d> dirs(ViewDirections().begin(), ViewDirections().end());
  release.EnsureViewpoints(dirs);

  ThreadPool pool(jobs);  // the build's only threads (Embree's BVH builds aside)
  StageContext context{options, release, pool, jobs, report};
  auto requested = [&](const Stage& stage) {
    return std::find(options.stages.begin(), options.stages.end(), stage.name()) !=
           options.stages.end();
  };
  for (const auto& stage : Stages()) {
    if (!requested(*stage)) continue;
    // Past ingest, a release without models has nothing to work on.
    if (!stage->depends_on().empty() && release.Count("models") == 0) {
      report.rejects = release.Rejects();
      return report;
    }
    const auto start = std::chrono::steady_clock::now();
    const std::size_t done = stage->Run(context);
    report.timings.push_back({std::string(stage->name()), SecondsSince(start), done});
  }
  for (const auto& t : report.timings)
    store::AddStageTiming(release.db(), t.stage, t.seconds, t.models_done);
  if (release.Count("models") == 0) {
    report.rejects = release.Rejects();
    return report;
  }

  if (options.dump_views) DumpViews(release, *options.dump_views);

  report.models_in_release = static_cast<std::size_t>(release.Count("models"));
  report.rejects = release.Rejects();
  // A model that failed a stage is listed among the rejects; it does not make the release
  // incomplete, but a model not yet attempted does.
  for (const auto& stage : Stages()) {
    if (!requested(*stage)) continue;
    for (auto& why : stage->Verify(context)) report.incomplete_reasons.push_back(std::move(why));
  }
  report.complete = report.incomplete_reasons.empty();
  return report;
}

}  // namespace capgrasp::release
