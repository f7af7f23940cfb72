#include "capgrasp/release/builder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>
#include <sstream>

#include "capgrasp/features/bag.h"
#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/repair.h"
#include "capgrasp/geometry/scales.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/grasp/planner.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/release/crosstests.h"
#include "capgrasp/release/inputs.h"
#include "capgrasp/release/sources.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/store/grasps_store.h"
#include "capgrasp/store/neighbours_store.h"
#include "capgrasp/store/release_meta.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/strings.h"
#include "capgrasp/views/contact_sheet.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/model_views.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp::release {
namespace fs = std::filesystem;
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

// Runs work() on `jobs` threads over batches, calling commit() on this thread in index order,
// so the release's rows come out in the same order whatever the thread timing.
template <typename Out>
void OrderedBatches(std::size_t n,
                    int jobs,
                    const std::function<Out(std::size_t)>& work,
                    const std::function<void(std::size_t, Out&)>& commit) {
  const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * jobs));
  for (std::size_t begin = 0; begin < n; begin += batch) {
    const std::size_t end = std::min(n, begin + batch);
    std::vector<Out> results(end - begin);
    ParallelFor(end - begin, jobs, [&](std::size_t k) { results[k] = work(begin + k); });
    for (std::size_t k = 0; k < results.size(); ++k) commit(begin + k, results[k]);
  }
}

// A per-model stage over `ids`, a batch at a time: load(id) reads a model's inputs on this thread
// (the connection is single-threaded), work(inputs) runs on `jobs` threads, and store(id,
// output, seconds) writes on this thread in id order. An exception from work() rejects that model
// for `stage` with its message; the other models go on. Returns how many were stored.
template <typename Input, typename Output>
std::size_t PerModelStage(store::ReleaseStore& release,
                          const std::vector<std::int64_t>& ids,
                          const std::string& stage,
                          int jobs,
                          Progress& progress,
                          const std::function<Input(std::int64_t)>& load,
                          const std::function<Output(const Input&)>& work,
                          const std::function<void(std::int64_t, Output&, double)>& store) {
  struct Result {
    Output output;
    double seconds = 0;
    std::string error;
  };
  std::size_t done = 0;
  const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * jobs));
  for (std::size_t begin = 0; begin < ids.size(); begin += batch) {
    const std::size_t end = std::min(ids.size(), begin + batch);
    std::vector<Input> inputs;
    for (std::size_t i = begin; i < end; ++i) inputs.push_back(load(ids[i]));
    OrderedBatches<Result>(
        end - begin,
        jobs,
        [&](std::size_t k) {
          const auto t0 = std::chrono::steady_clock::now();
          Result r;
          try {
            r.output = work(inputs[k]);
          } catch (const std::exception& e) {
            r.error = e.what();
          }
          r.seconds = Seconds(t0);
          return r;
        },
        [&](std::size_t k, Result& r) {
          const auto id = ids[begin + k];
          if (r.error.empty()) {
            store(id, r.output, r.seconds);
            ++done;
          } else {
            const auto m = release.Model(id);
            release.InsertReject({m.source_path, m.name, stage, r.error});
          }
          progress.Advance();
        });
  }
  return done;
}

struct IngestResult {
  bool ok = false;
  std::string reason;
  store::ModelRecord model;
  Mesh mesh;
  double seconds = 0;
};

IngestResult Ingest(const SourceItem& item) {
  const auto start = std::chrono::steady_clock::now();
  IngestResult r;
  try {
    MeshLoadOptions load;
    load.units = item.units;
    // Unitless or catalog-sized meshes are rescaled after loading; only bound them loosely.
    if (!IsMetric(item.units) || item.size_m) {
      load.max_extent_m = 1e12;
      load.min_extent_m = 1e-12;
    }
    load.drop_degenerate_triangles = false;  // the repair drops and counts them
    // The stored mesh is the repaired one (geometry/repair.h): welded, consistently wound,
    // closed parts outward, so no later stage depends on the file's winding.
    RepairStats repair;
    r.mesh = RepairMesh(LoadMesh(item.path, load), RepairOptions{}, &repair);
    ValidateMesh(r.mesh, load, item.path.string());
    double factor = MetresPerUnit(item.units);
    MeshStats stats = ComputeMeshStats(r.mesh);
    double rescale = 1.0;
    if (item.size_m) {
      rescale = *item.size_m / stats.aabb_size().maxCoeff();
    } else if (!IsMetric(item.units)) {
      rescale = kToyReferenceRadiusM / stats.sphere_radius_m;
    }
    if (rescale != 1.0) {
      // The bounding sphere is a heuristic on float vertices, not exactly scale-equivariant
      // (2e-5 off on a psb jet): a second step brings the measured size onto the target.
      const bool by_box = item.size_m.has_value();
      const double target = by_box ? *item.size_m : kToyReferenceRadiusM;
      for (int pass = 0; pass < 3 && rescale != 1.0; ++pass) {
        r.mesh.Scale(rescale);
        factor *= rescale;
        repair.weld_tolerance_m *= rescale;
        ValidateMesh(r.mesh, MeshLoadOptions{}, item.path.string());
        stats = ComputeMeshStats(r.mesh);
        const double size = by_box ? stats.aabb_size().maxCoeff() : stats.sphere_radius_m;
        rescale = std::abs(size - target) > 1e-7 * target ? target / size : 1.0;
      }
    }
    r.model.name = item.name;
    r.model.class_name = item.class_name;
    r.model.source_path = item.path.string();
    r.model.units = item.units;
    r.model.metres_per_unit = factor;
    r.model.mass_kg = item.mass_kg;
    r.model.stats = stats;
    r.model.repair = repair;
    r.ok = true;
  } catch (const std::exception& e) {
    // Any failure on one file (bad data, out of memory on an absurd file) rejects that file
    // only; the build goes on with the others.
    r.reason = e.what();
    r.mesh = Mesh{};
  }
  r.seconds = Seconds(start);
  return r;
}

// A uniformly random rotation (Shoemake's quaternion) drawn from the seed and the model's name,
// so every rebuild turns each model the same way.
Eigen::Matrix3d RandomRotation(std::uint64_t seed, const std::string& name) {
  std::uint64_t h = seed ^ 0x9E3779B97F4A7C15ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001B3ull;  // FNV-1a
  std::mt19937_64 rng(h);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double u1 = u(rng), u2 = u(rng), u3 = u(rng);
  const double a = std::sqrt(1 - u1), b = std::sqrt(u1);
  const Eigen::Quaterniond q(a * std::sin(2 * std::numbers::pi * u2),
                             a * std::cos(2 * std::numbers::pi * u2),
                             b * std::sin(2 * std::numbers::pi * u3),
                             b * std::cos(2 * std::numbers::pi * u3));
  return q.normalized().toRotationMatrix();
}

struct RenderResult {
  bool ok = false;
  std::string reason;
  std::vector<store::ViewRecord> views;
  double seconds = 0;
};

std::vector<std::uint8_t> EncodePng(const cv::Mat& image, const std::string& what) {
  std::vector<std::uint8_t> png;
  if (!cv::imencode(".png", image, png))
    ThrowInternal(__FILE__, __LINE__, "PNG encoding failed: " + what);
  return png;
}

RenderResult Render(const EmbreeDevice& device,
                    const Mesh& mesh,
                    const store::ModelRecord& model,
                    const BuildOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  RenderResult r;
  try {
    EmbreeScene scene(device, mesh);
    ModelViewOptions view_options;
    view_options.resolution = options.view_resolution;
    view_options.jobs = 1;  // models already run in parallel
    std::vector<ModelView> views;
    if (options.view_rotation_seed) {
      // The model turned by a random rotation = its view lattice turned by the inverse: view i
      // looks from R d_i. Cap membership is unchanged (angles between views are kept).
      const Eigen::Matrix3d rotation = RandomRotation(*options.view_rotation_seed, model.name);
      for (int i = 0; i < kNumViews; ++i)
        views.push_back(RenderModelView(scene,
                                        model.stats.sphere_center,
                                        model.stats.sphere_radius_m,
                                        rotation * ViewDirections()[i],
                                        view_options,
                                        i));
    } else {
      views = RenderModelViews(
          scene, model.stats.sphere_center, model.stats.sphere_radius_m, view_options);
    }
    for (const auto& v : views) {
      store::ViewRecord rec;
      rec.model_id = model.model_id;
      rec.view_index = v.index;
      rec.direction = v.direction;
      rec.width = v.image8.cols;
      rec.height = v.image8.rows;
      rec.camera_distance_m = v.frame.distance_m;
      rec.fov_rad = 2 * std::atan(v.frame.intrinsics.width / (2 * v.frame.intrinsics.fx));
      if (v.pixels > 0) {
        rec.depth_min_m = v.depth_min_m;
        rec.depth_max_m = v.depth_max_m;
      }
      rec.pixels = v.pixels;
      const cv::Mat image8 =
          options.framing == Framing::kSphere
              ? v.image8
              : MakeSilhouetteView(v.depth,
                                   v.frame.intrinsics,
                                   CanonicalViewOptions{.size = options.view_resolution})
                    .image8;
      rec.image_png = EncodePng(image8, model.name);
      r.views.push_back(std::move(rec));
    }
    r.ok = true;
  } catch (const std::exception& e) {
    r.reason = e.what();
  }
  r.seconds = Seconds(start);
  return r;
}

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

// Models still missing `stage`, less those that failed it before (listed in rejects): a
// rerun does not retry a reject.
std::vector<std::int64_t> ModelsToDo(store::ReleaseStore& release, const std::string& stage) {
  std::set<std::string> failed;
  for (const auto& r : release.Rejects())
    if (r.stage == stage) failed.insert(r.source_path);
  std::vector<std::int64_t> ids;
  for (auto id : release.ModelsMissingStage(stage))
    if (failed.empty() || !failed.count(release.Model(id).source_path)) ids.push_back(id);
  return ids;
}

// The model's 60 view directions as rendered (a rotated lattice differs per model).
std::vector<Eigen::Vector3d> ViewDirectionsOf(store::ReleaseStore& release, std::int64_t id) {
  std::vector<Eigen::Vector3d> dirs(kNumViews, Eigen::Vector3d::Zero());
  auto st = release.db().Prepare(
      "SELECT view_index, dir_x, dir_y, dir_z FROM views WHERE model_id = ?1 ORDER BY 1");
  st.Bind(1, id);
  int n = 0;
  while (st.Step()) {
    const auto v = st.Int(0);
    if (v < 0 || v >= kNumViews)
      ThrowDatabase("view index " + std::to_string(v) + " of model " + std::to_string(id));
    dirs[v] = Eigen::Vector3d(st.Double(1), st.Double(2), st.Double(3));
    ++n;
  }
  if (n != kNumViews)
    ThrowDatabase("model " + std::to_string(id) + " has " + std::to_string(n) + " views, not 60");
  return dirs;
}

}  // namespace

std::vector<std::string> ParseStages(const std::string& text) {
  const auto items = SplitString(text, ',');
  if (items.size() == 1 && items[0] == "all") return AllStages();
  std::vector<std::string> out;
  for (const auto& s : items) {
    if (std::find(AllStages().begin(), AllStages().end(), s) == AllStages().end()) {
      std::string known;
      for (const auto& k : AllStages()) known += (known.empty() ? "" : ", ") + k;
      ThrowInvalid("--stages: unknown stage '" + s + "' (known: " + known + ", all)");
    }
    if (std::find(out.begin(), out.end(), s) == out.end()) out.push_back(s);
  }
  if (out.empty()) ThrowInvalid("--stages: empty list");
  // Pipeline order, whatever order they were given in.
  std::vector<std::string> ordered;
  for (const auto& s : AllStages())
    if (std::find(out.begin(), out.end(), s) != out.end()) ordered.push_back(s);
  return ordered;
}

std::string ParametersJson(const BuildOptions& options) {
  nlohmann::ordered_json j;
  j["scales"] = options.scales;
  j["view_resolution"] = options.view_resolution;
  j["views"] = kNumViews;
  j["toy_reference_radius_m"] = kToyReferenceRadiusM;
  j["distance_factor"] = ModelViewOptions{}.distance_factor;
  j["directory_units"] = LengthUnitName(options.directory_units);
  // By canonical path and content, so another spelling of the same file resumes.
  j["classes"] = nlohmann::json::parse(options.classes ? DescribeFileJson(*options.classes)
                                                       : std::string("null"));
  j["framing"] = FramingName(options.framing);
  j["view_rotation_seed"] = options.view_rotation_seed ? nlohmann::json(*options.view_rotation_seed)
                                                       : nlohmann::json(nullptr);
  const CanonicalViewOptions canonical{.size = options.view_resolution};
  j["canonical"] = {{"size", canonical.size},
                    {"fill", canonical.fill},
                    {"depth_levels_per_pixel", canonical.depth_levels_per_pixel},
                    {"min_pixels", canonical.min_pixels}};
  j["sift"] = nlohmann::json::parse(options.sift.ToJson());
  j["codebook"] = nlohmann::json::parse(options.codebook.ToJson());
  j["grasps"] = {{"hand", options.hand},
                 {"mu", options.mu},
                 {"grasps_per_instance", options.grasps_per_instance},
                 {"seed", options.grasp_seed},
                 {"trials", options.grasp_trials}};
  j["neighbours"] = {{"count", options.neighbours.count},
                     {"omega_sr", options.neighbours.omega_sr},
                     {"distance", NeighbourDistanceName(options.neighbours.distance)},
                     {"alignment", "whole model, view 0, aligner defaults"}};
  j["crosstests"] = {{"neighbours", options.crosstest_neighbours},
                     {"transfer", "approach-to-contact"},
                     {"backoff_m", options.transfer.backoff_m},
                     {"max_travel_m", options.transfer.max_travel_m},
                     {"approach_gap_m", options.transfer.approach_gap_m}};
  return j.dump();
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

BuildReport RunBuild(const BuildOptions& options) {
  if (options.inputs.empty() && options.stages.front() == "ingest")
    ThrowInvalid("no --input given");
  if (options.view_resolution < 16 || options.view_resolution > 4096)
    ThrowInvalid("--view-size: " + std::to_string(options.view_resolution) +
                 " is outside [16, 4096]");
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
    store::RecordInputs(release.db(), DescribeInputsJson(options.inputs, so), HardwareJobs(), jobs);
  }
  std::vector<Eigen::Vector3d> dirs(ViewDirections().begin(), ViewDirections().end());
  release.EnsureViewpoints(dirs);

  auto has = [&](const char* stage) {
    return std::find(options.stages.begin(), options.stages.end(), stage) != options.stages.end();
  };

  if (has("ingest")) {
    const auto start = std::chrono::steady_clock::now();
    SourceOptions so;
    so.directory_units = options.directory_units;
    so.classes = options.classes;
    Sources found = DiscoverSources(options.inputs, so);
    report.ignored_files = found.ignored_files;
    const auto known = release.KnownSources();
    for (const auto& r : found.rejects)
      if (!known.count(r.path)) release.InsertReject({r.path, r.name, "ingest", r.reason});
    std::vector<SourceItem> todo;
    for (auto& item : found.items)
      if (!known.count(item.path.string())) todo.push_back(std::move(item));
    Progress progress("ingest", todo.size(), options.quiet);
    std::size_t done = 0;
    OrderedBatches<IngestResult>(
        todo.size(),
        jobs,
        [&](std::size_t i) { return Ingest(todo[i]); },
        [&](std::size_t i, IngestResult& r) {
          if (r.ok) {
            release.InsertModel(r.model, r.mesh, options.scales, r.seconds);
            ++done;
          } else {
            release.InsertReject({todo[i].path.string(), todo[i].name, "ingest", r.reason});
          }
          r = IngestResult{};  // free the mesh
          progress.Advance();
        });
    progress.Finish();
    report.models_added = done;
    report.timings.push_back({"ingest", Seconds(start), done});
  }

  if (has("render")) {
    const auto start = std::chrono::steady_clock::now();
    EmbreeDevice device("threads=" + std::to_string(jobs));
    const auto ids = ModelsToDo(release, "render");
    Progress progress("render", ids.size(), options.quiet);
    std::vector<store::ModelRecord> models;
    std::vector<Mesh> meshes;
    std::size_t done = 0;
    // Meshes are read by this thread (the connection is single-threaded), a batch at a time.
    const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * jobs));
    for (std::size_t begin = 0; begin < ids.size(); begin += batch) {
      const std::size_t end = std::min(ids.size(), begin + batch);
      models.clear();
      meshes.clear();
      for (std::size_t i = begin; i < end; ++i) {
        models.push_back(release.Model(ids[i]));
        meshes.push_back(release.LoadMesh(ids[i]));
      }
      OrderedBatches<RenderResult>(
          end - begin,
          jobs,
          [&](std::size_t k) { return Render(device, meshes[k], models[k], options); },
          [&](std::size_t k, RenderResult& r) {
            if (r.ok) {
              release.InsertViews(models[k].model_id, r.views, r.seconds);
              ++done;
            } else {
              release.InsertReject({models[k].source_path, models[k].name, "render", r.reason});
            }
            progress.Advance();
          });
    }
    progress.Finish();
    report.timings.push_back({"render", Seconds(start), done});
  }

  if (release.Count("models") == 0) {
    report.rejects = release.Rejects();
    return report;  // nothing usable: the later stages have nothing to work on
  }

  if (has("features")) {
    const auto start = std::chrono::steady_clock::now();
    options.sift.Validate();
    // The builder parallelises over models; OpenCV's own pool on top of that oversubscribes
    // the cores (SIFT on one 256 x 256 view: 58 ms with it, 22 ms without, on 2 loaded cores).
    cv::setNumThreads(1);
    const auto unrendered = release.ModelsMissingStage("render");  // ascending
    std::vector<std::int64_t> ids;  // models with views and without features
    for (auto id : ModelsToDo(release, store::kFeaturesStage))
      if (!std::binary_search(unrendered.begin(), unrendered.end(), id)) ids.push_back(id);
    Progress progress("features", ids.size(), options.quiet);
    const std::size_t done =
        PerModelStage<std::vector<store::ViewRecord>, std::vector<ViewFeatures>>(
            release,
            ids,
            store::kFeaturesStage,
            jobs,
            progress,
            [&](std::int64_t id) { return release.Views(id); },
            [&](const std::vector<store::ViewRecord>& views) {
              std::vector<ViewFeatures> features;
              for (const auto& v : views) {
                const cv::Mat img = cv::imdecode(v.image_png, cv::IMREAD_UNCHANGED);
                if (img.empty() || img.type() != CV_8UC1)
                  ThrowDatabase("view " + std::to_string(v.view_index) + " of model " +
                                std::to_string(v.model_id) + " is not an 8-bit PNG");
                ViewFeatures f = ExtractSift(img, options.sift);
                f.view_index = v.view_index;
                features.push_back(std::move(f));
              }
              return features;
            },
            [&](std::int64_t id, std::vector<ViewFeatures>& features, double seconds) {
              store::InsertViewFeatures(release.db(), id, features, seconds);
            });
    progress.Finish();
    report.timings.push_back({"features", Seconds(start), done});
  }

  if (has("codebook")) {
    const auto start = std::chrono::steady_clock::now();
    std::size_t done = 0;
    const bool have_codebook = store::LoadCodebook(release.db()).has_value();
    if (have_codebook) {
      // Models that got features after the codebook was trained would be bagged against words
      // that never saw them: a clean build would differ, so refuse.
      const auto untrained = release.ModelsMissingStage("codebook");
      const auto featureless = release.ModelsMissingStage(store::kFeaturesStage);
      std::size_t stale = 0;
      for (auto id : untrained)
        if (!std::binary_search(featureless.begin(), featureless.end(), id)) ++stale;
      if (stale > 0)
        ThrowInvalid("codebook: " + std::to_string(stale) +
                     " models got their features after this release's codebook was built; "
                     "build the grown collection into a new release (--out)");
    } else {
      // Training features: per model, the views chosen by the codebook options.
      std::vector<std::uint8_t> training;
      for (const auto& model : release.Models()) {
        const auto features = store::LoadViewFeatures(release.db(), model.model_id);
        if (features.empty()) continue;
        std::vector<int> chosen;
        if (options.codebook.training == TrainingSelection::kObbFaceViews)
          chosen = TrainingViews(model.stats.obb.axes);
        for (const auto& f : features) {
          if (!chosen.empty() &&
              std::find(chosen.begin(), chosen.end(), f.view_index) == chosen.end())
            continue;
          training.insert(training.end(), f.descriptors.begin(), f.descriptors.end());
        }
      }
      const std::size_t n = training.size() / 128;
      if (n < static_cast<std::size_t>(options.codebook.target_words))
        ThrowInvalid("codebook: " + std::to_string(n) + " training features, fewer than the " +
                     std::to_string(options.codebook.target_words) +
                     " words asked for (--codebook-words); add models or ask for fewer words");
      CodebookOptions co = options.codebook;
      co.jobs = jobs;
      if (!options.quiet)
        std::fprintf(stderr,
                     "codebook: %s over %zu training features, %d words wanted\n",
                     std::string(CodebookMethodName(co.method)).c_str(),
                     n,
                     co.target_words);
      const Codebook codebook = BuildCodebook(training, co, nullptr);
      // Marks first, codebook second: a build killed between the two has no codebook and
      // simply trains it again.
      {
        store::Transaction tx(release.db());
        auto mark = release.db().Prepare(
            "INSERT OR REPLACE INTO model_stages (model_id, stage, finished_at, seconds) "
            "VALUES (?1, 'codebook', ?2, 0)");
        const auto featureless = release.ModelsMissingStage(store::kFeaturesStage);
        for (const auto& model : release.Models())
          if (!std::binary_search(featureless.begin(), featureless.end(), model.model_id))
            mark.Bind(1, model.model_id).Bind(2, UtcNowIso8601()).Run();
        tx.Commit();
      }
      store::SaveCodebook(release.db(), codebook);
      if (!options.quiet)
        std::fprintf(stderr,
                     "codebook: %d words (%s)\n",
                     codebook.size(),
                     codebook.stats.converged ? "converged" : "not converged");
      done = 1;
    }
    report.timings.push_back({"codebook", Seconds(start), done});
  }

  if (has("bags")) {
    const auto start = std::chrono::steady_clock::now();
    const auto codebook = store::LoadCodebook(release.db());
    if (!codebook) ThrowInvalid("bags: the release has no codebook; run the codebook stage first");
    const Quantiser quantiser(*codebook);
    const auto featureless = release.ModelsMissingStage(store::kFeaturesStage);
    std::vector<std::int64_t> ids;  // models with features and without bags
    for (auto id : ModelsToDo(release, store::kBagsStage))
      if (!std::binary_search(featureless.begin(), featureless.end(), id)) ids.push_back(id);
    Progress progress("bags", ids.size(), options.quiet);
    std::size_t done = 0;
    for (auto id : ids) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto features = store::LoadViewFeatures(release.db(), id);
      std::vector<store::ViewBag> bags;  // none when the model has no feature rows
      for (const auto& f : features) {
        const auto words = quantiser.Nearest(f.descriptors, jobs);
        bags.push_back({f.view_index, Bag::FromCodewords(quantiser.size(), words)});
      }
      store::InsertViewBags(release.db(), id, bags, Seconds(t0));
      ++done;
      progress.Advance();
    }
    progress.Finish();
    report.timings.push_back({"bags", Seconds(start), done});
  }

  if (has("grasps")) {
    const auto start = std::chrono::steady_clock::now();
    const HandModel hand = LoadHand(options.hand);
    PlannerOptions planner;
    planner.max_grasps = options.grasps_per_instance;
    planner.max_evaluations = std::max(planner.max_evaluations, 4 * options.grasps_per_instance);
    planner.max_trials = options.grasp_trials;
    planner.seed = options.grasp_seed;
    planner.autograsp.quality.mu = options.mu;
    planner.Check();
    const auto ids = ModelsToDo(release, store::kGraspsStage);
    Progress progress("grasps", ids.size(), options.quiet);
    struct MeshAndInstances {
      Mesh mesh;
      std::vector<store::InstanceRecord> instances;
    };
    const std::size_t done = PerModelStage<MeshAndInstances, std::vector<store::StoredGrasp>>(
        release,
        ids,
        store::kGraspsStage,
        jobs,
        progress,
        [&](std::int64_t id) {
          return MeshAndInstances{release.LoadMesh(id), release.Instances(id)};
        },
        [&](const MeshAndInstances& model) {
          std::vector<store::StoredGrasp> grasps;
          for (const auto& instance : model.instances) {
            Mesh scaled = model.mesh;
            scaled.Scale(instance.scale);
            const PlanResult plan = PlanGrasps(hand, GraspObject(scaled), planner);
            for (std::size_t g = 0; g < plan.grasps.size(); ++g)
              grasps.push_back({instance.instance_id, static_cast<int>(g), plan.grasps[g]});
          }
          return grasps;
        },
        [&](std::int64_t id, std::vector<store::StoredGrasp>& grasps, double seconds) {
          store::InsertGrasps(release.db(), id, grasps, seconds);
        });
    progress.Finish();
    report.timings.push_back({"grasps", Seconds(start), done});
  }

  if (has("neighbours")) {
    const auto start = std::chrono::steady_clock::now();
    options.neighbours.Check();
    // Every model with bags is a candidate; a model still to be bagged would change the lists.
    std::set<std::string> failed;
    for (const auto& r : release.Rejects()) failed.insert(r.source_path);
    for (auto id : release.ModelsMissingStage(store::kBagsStage))
      if (!failed.count(release.Model(id).source_path))
        ThrowInvalid("neighbours: model " + std::to_string(id) +
                     " has no bags yet; run the bags stage first");
    std::vector<std::int64_t> candidates;
    std::vector<std::vector<Bag>> candidate_bags;
    for (auto& [id, bags] : store::LoadAllViewBags(release.db())) {
      if (bags.size() != static_cast<std::size_t>(kNumViews)) continue;
      candidates.push_back(id);
      std::vector<Bag> by_view(kNumViews);
      for (auto& b : bags) by_view.at(b.view_index) = std::move(b.bag);
      candidate_bags.push_back(std::move(by_view));
    }
    const NeighbourIndex index(candidates, candidate_bags, options.neighbours);
    std::vector<std::int64_t> ids;  // models with bags and without neighbours
    for (auto id : ModelsToDo(release, store::kNeighboursStage))
      if (std::binary_search(candidates.begin(), candidates.end(), id)) ids.push_back(id);
    const double omega = options.neighbours.omega_sr;
    EmbreeDevice device("threads=1");
    struct Prepared {
      Mesh mesh;
      MeshStats stats;
      std::vector<Eigen::Vector3d> directions;
      std::vector<Bag> bags;
    };
    auto load = [&](std::int64_t id) {
      Prepared p{release.LoadMesh(id), release.Model(id).stats, ViewDirectionsOf(release, id), {}};
      const auto k =
          std::lower_bound(candidates.begin(), candidates.end(), id) - candidates.begin();
      p.bags = candidate_bags[k];
      return p;
    };
    auto prepare = [&](const Prepared& p) {
      return align::PrepareModel(device, p.mesh, p.stats, p.directions, p.bags);
    };
    // The neighbours' side of every alignment: each model named as a neighbour, as a source,
    // prepared once.
    std::map<std::int64_t, std::vector<NeighbourMatch>> nearest;
    std::set<std::int64_t> named;
    for (auto id : ids) {
      nearest[id] = index.Nearest(id);
      for (const auto& m : nearest[id]) named.insert(m.model_id);
    }
    std::map<std::int64_t, align::AlignSource> sources;
    std::map<std::int64_t, std::string> source_errors;  // rejects the models that name them
    {
      const std::vector<std::int64_t> list(named.begin(), named.end());
      Progress progress("neighbour sources", list.size(), options.quiet);
      std::vector<Prepared> loaded;
      const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * jobs));
      for (std::size_t begin = 0; begin < list.size(); begin += batch) {
        const std::size_t end = std::min(list.size(), begin + batch);
        loaded.clear();
        for (std::size_t i = begin; i < end; ++i) loaded.push_back(load(list[i]));
        using Source = std::pair<align::AlignSource, std::string>;
        OrderedBatches<Source>(
            end - begin,
            jobs,
            [&](std::size_t k) {
              try {
                return Source{NeighbourSource(prepare(loaded[k]), omega), ""};
              } catch (const std::exception& e) {
                return Source{align::AlignSource{}, e.what()};
              }
            },
            [&](std::size_t k, Source& s) {
              if (s.second.empty())
                sources[list[begin + k]] = std::move(s.first);
              else
                source_errors[list[begin + k]] = s.second;
              progress.Advance();
            });
      }
      progress.Finish();
    }
    Progress progress("neighbours", ids.size(), options.quiet);
    struct Work {
      std::int64_t id = 0;
      Prepared model;
    };
    const std::size_t done = PerModelStage<Work, std::vector<store::NeighbourRecord>>(
        release,
        ids,
        store::kNeighboursStage,
        jobs,
        progress,
        [&](std::int64_t id) {
          return Work{id, load(id)};
        },
        [&](const Work& w) {
          const align::AlignModel model = prepare(w.model);
          std::vector<store::NeighbourRecord> rows;
          for (const NeighbourMatch& m : nearest.at(w.id)) {
            if (const auto e = source_errors.find(m.model_id); e != source_errors.end())
              ThrowInvalid("neighbour model " + std::to_string(m.model_id) +
                           " could not be prepared for alignment: " + e->second);
            const NeighbourAlignment a = AlignNeighbour(model, sources.at(m.model_id));
            rows.push_back({w.id,
                            static_cast<int>(rows.size()),
                            m.model_id,
                            m.distance,
                            a.transform,
                            a.residual_m,
                            a.inlier_fraction});
          }
          return rows;
        },
        [&](std::int64_t id, std::vector<store::NeighbourRecord>& rows, double seconds) {
          store::InsertNeighbours(release.db(), id, rows, seconds);
        });
    progress.Finish();
    report.timings.push_back({"neighbours", Seconds(start), done});
  }

  if (has("crosstests")) {
    const auto start = std::chrono::steady_clock::now();
    const HandModel hand = LoadHand(options.hand);
    CrossTestOptions co;
    co.neighbours = options.crosstest_neighbours;
    co.transfer = options.transfer;
    co.autograsp.quality.mu = options.mu;
    co.Check();
    // Models with grasps and neighbours, without cross-tests.
    const auto graspless = release.ModelsMissingStage(store::kGraspsStage);
    const auto lonely = release.ModelsMissingStage(store::kNeighboursStage);
    std::vector<std::int64_t> ids;
    for (auto id : ModelsToDo(release, store::kCrossTestsStage))
      if (!std::binary_search(graspless.begin(), graspless.end(), id) &&
          !std::binary_search(lonely.begin(), lonely.end(), id))
        ids.push_back(id);
    Progress progress("crosstests", ids.size(), options.quiet);
    const std::size_t done = PerModelStage<CrossTestInput, std::vector<store::CrossTestRecord>>(
        release,
        ids,
        store::kCrossTestsStage,
        jobs,
        progress,
        [&](std::int64_t id) {
          CrossTestInput in;
          in.model_id = id;
          in.instances = release.Instances(id);
          in.grasps = store::LoadModelGrasps(release.db(), id);
          for (const auto& n : store::LoadNeighbours(release.db(), id)) {
            if (static_cast<int>(in.targets.size()) >= co.neighbours) break;
            in.targets.push_back({n.rank,
                                  n.transform,
                                  std::make_shared<const Mesh>(release.LoadMesh(n.neighbour_id)),
                                  release.Instances(n.neighbour_id)});
          }
          return in;
        },
        [&](const CrossTestInput& in) { return CrossTestModel(hand, in, co); },
        [&](std::int64_t id, std::vector<store::CrossTestRecord>& rows, double seconds) {
          store::InsertCrossTests(release.db(), id, rows, seconds);
        });
    progress.Finish();
    report.timings.push_back({"crosstests", Seconds(start), done});
  }

  for (const auto& t : report.timings)
    store::AddStageTiming(release.db(), t.stage, t.seconds, t.models_done);

  if (options.dump_views) DumpViews(release, *options.dump_views);

  report.models_in_release = static_cast<std::size_t>(release.Count("models"));
  report.rejects = release.Rejects();
  report.complete = true;
  // A model that failed a stage is listed among the rejects; it does not make the release
  // incomplete, but a model not yet attempted does.
  std::set<std::string> failed;
  for (const auto& r : report.rejects) failed.insert(r.source_path);
  for (const auto& stage : options.stages) {
    if (stage == "ingest") continue;
    if (stage == "codebook") {
      if (!store::LoadCodebook(release.db())) {
        report.complete = false;
        report.incomplete_reasons.push_back(
            "stage codebook: no codebook stored (its features stage is missing or failed)");
      }
      continue;
    }
    std::vector<std::string> missing;
    for (auto id : release.ModelsMissingStage(stage))
      if (const auto model = release.Model(id); !failed.count(model.source_path))
        missing.push_back(model.source_path);
    if (!missing.empty()) {
      report.complete = false;
      std::string why = "stage " + stage + ": " + std::to_string(missing.size()) +
                        (missing.size() == 1 ? " model" : " models") +
                        " not done and not rejected (first: " + missing.front() +
                        "); run the build again to resume";
      report.incomplete_reasons.push_back(why);
    }
  }
  return report;
}

}  // namespace capgrasp::release
