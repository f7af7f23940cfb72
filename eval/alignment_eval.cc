// capgrasp-eval alignment: partial scans of every model of a release, rendered with a known
// random pose, aligned back to the same model (ADD-S, success under 0.1 diameter, rotation
// error, time) by ours and three baselines (principal axes + ICP, centroid + ICP, and Open3D's
// FPFH + RANSAC + ICP through the optional capgrasp-align-open3d binary); then scans aligned to
// the other models of their class against an exhaustive ICP search (24 axis rotations + ours).
#include "alignment_eval.h"

#include <unistd.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <numeric>
#include <random>
#include <sstream>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/measures.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/store/grasp_database.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/strings.h"
#include "capgrasp/views/sensor.h"
#include "capgrasp/views/shaded_render.h"
#include "scan_sim.h"

namespace capgrasp::eval_cli {

const char* const kAlignmentUsage = R"(
  capgrasp-eval alignment --db RELEASE --json OUT.json [--omega LIST] [--scans N]
                          [--models N] [--different N] [--open3d BIN] [--pictures DIR]
                          [--different-targets N] [--candidates K] [--correspondence samples|surface]
                          [--roll-peaks] [--methods LIST] [--jobs N] [--quiet]

Alignment benchmark (issue 5). Every model of the release (its stored metric mesh, its 60 view
bags) is scanned N times per Omega (default 2; --omega default 0,pi) with a seeded random pose
and centre direction: 640 x 480, fx = fy = 525 px, 0.5 to 1.0 m away, noise on, a camera at the
centre and a ring on the cap boundary as in the retrieval scan mode. Each scan is aligned to the
same model by: ours (rough stage from the caps and silhouettes, symmetry restarts and the
principal-axes starts screened by short ICPs and selected by robust cost, then trimmed
point-to-plane ICP), previous (ours selecting by the trimmed mean distance, the previous
default), paper (one candidate view, the centroid on the
centre of mass, no restarts), pca (principal axes,
4 sign flips, ICP, best kept), centroid (ICP from the centroid alone) and, with --open3d BIN,
open3d (FPFH + RANSAC + point-to-plane ICP). Reported: ADD-S (mean distance of model points under
the estimated pose to the nearest under the true one), the share under 0.1 x diameter, rotation
error of the models without rotational symmetry, time per alignment. --different N: the first N
Omega = pi scans of each classified model aligned to the other models of its class (at most
--different-targets of them, in release order): mean
scan-to-model surface distance of ours against the best of an exhaustive search (ICP from the 24
axis-aligned rotations and from ours), share within 10% of it, times. --pictures DIR: three
overlays (scan points on the shaded model). --candidates: model views tried (default 3);
--roll-peaks: both roll peaks of each view are candidates for the short-ICP selection.
)";

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;
using align::AlignModel;
using align::AlignSource;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
double ThreadCpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

struct Entry {
  std::int64_t id = 0;
  std::string name, class_name;
  std::shared_ptr<const Mesh> mesh;
  MeshStats stats;
  AlignModel model;
  double diameter = 0;
  bool symmetric = false;
  double symmetry_score = 0;
  double prep_seconds = 0;
};

struct Scan {
  int entry = 0;
  SolidAngle omega = SolidAngle::kPi;
  int index = 0;
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();  // world (source) -> model
  AlignSource source;
  align::ScanSize size;
  double source_seconds = 0;
};

struct Outcome {
  int scan = 0;
  std::string method;
  Eigen::Isometry3d transform = Eigen::Isometry3d::Identity();
  double seconds = 0, cpu_seconds = 0;
  double rms = 0, inlier = 0, overlap = -1;
  int view = -1, iterations = 0;
  double rough_ms = 0, icp_ms = 0;
  double adds = 0, adds_rel = 0, rot_deg = -1;
};

void Score(Outcome& o, const Scan& s, const Entry& e) {
  o.adds = align::AddSError(e.model, o.transform, s.truth, 8);
  o.adds_rel = o.adds / e.diameter;
  o.rot_deg = e.symmetric ? -1
                          : align::RotationErrorRad(o.transform.linear(), s.truth.linear()) * 180 /
                                std::numbers::pi;
}

Outcome FromResult(
    int scan, const std::string& method, const align::AlignResult& r, double seconds, double cpu) {
  Outcome o;
  o.scan = scan;
  o.method = method;
  o.transform = r.transform;
  o.seconds = seconds;
  o.cpu_seconds = cpu;
  o.rms = r.icp.rms_m;
  o.inlier = r.icp.inlier_fraction;
  o.overlap = r.best.view >= 0 ? r.best.overlap : -1;
  o.view = r.best.view;
  o.iterations = r.icp.iterations;
  o.rough_ms = r.rough_seconds * 1000;
  o.icp_ms = r.icp_seconds * 1000;
  return o;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * v.size()))];
}
std::string Fixed(double v, int digits = 3) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

void WriteXyzn(const fs::path& path, const align::OrientedPoints& pts) {
  std::ofstream f(path);
  f << std::setprecision(9);
  for (std::size_t i = 0; i < pts.size(); ++i)
    f << pts.points[i].x() << ' ' << pts.points[i].y() << ' ' << pts.points[i].z() << ' '
      << pts.normals[i].x() << ' ' << pts.normals[i].y() << ' ' << pts.normals[i].z() << '\n';
  if (!f) ThrowIo("cannot write " + path.string());
}

// Scan points (red) on the shaded model, seen from the scan's centre direction in the model frame.
void WriteOverlay(const fs::path& path,
                  const Entry& model,
                  const AlignSource& source,
                  const Eigen::Isometry3d& model_from_source,
                  const std::string& /*title*/) {
  ShadedScene scene;
  scene.meshes.push_back({.mesh = model.mesh, .colour = {0.75, 0.75, 0.78}});
  const align::OrientedPoints shown = align::Subsample(source.points, 1500);
  for (const auto& p : shown.points)
    scene.markers.push_back({.position = model_from_source * p,
                             .colour = {0.9, 0.1, 0.1},
                             .radius = 2.0,
                             .radius_in_pixels = true});
  const PinholeIntrinsics k{
      .width = 640, .height = 480, .fx = 700, .fy = 700, .cx = 319.5, .cy = 239.5};
  const Eigen::Vector3d dir = model_from_source.linear() * source.center_direction;
  // A little off the scan's own direction, so the depth of the fit shows.
  const Eigen::Vector3d from = (dir + 0.5 * dir.unitOrthogonal()).normalized();
  const Eigen::Isometry3d cam =
      FitCameraToSphere(model.stats.sphere_center, model.stats.sphere_radius_m, from, k);
  WriteColourPng(path, RenderShaded(scene, k, cam).bgr);
}

}  // namespace

int RunAlignment(const std::vector<std::string>& argv) {
  const CliArgs args = ParseCliArgs(argv,
                                    {"--db",
                                     "--json",
                                     "--omega",
                                     "--scans",
                                     "--models",
                                     "--different",
                                     "--open3d",
                                     "--pictures",
                                     "--candidates",
                                     "--correspondence",
                                     "--jobs",
                                     "--methods",
                                     "--different-targets"},
                                    {"--quiet", "--roll-peaks"});
  const fs::path db_path = args.Required("--db");
  const fs::path json_path = args.Required("--json");
  std::vector<SolidAngle> omegas = {SolidAngle::k0, SolidAngle::kPi};
  if (auto list = args.Get("--omega")) {
    omegas.clear();
    for (const std::string& item : SplitString(*list, ',')) omegas.push_back(ParseSolidAngle(item));
    if (omegas.empty()) throw UsageError{"--omega: empty list"};
  }
  const int scans_per = args.Has("--scans") ? IntArg(*args.Get("--scans"), "--scans", 1, 100) : 2;
  const int max_models =
      args.Has("--models") ? IntArg(*args.Get("--models"), "--models", 1, 1000000) : 1000000;
  const int different =
      args.Has("--different") ? IntArg(*args.Get("--different"), "--different", 0, 100) : 0;
  const int different_targets =
      args.Has("--different-targets")
          ? IntArg(*args.Get("--different-targets"), "--different-targets", 1, 1000)
          : 1000;
  const int jobs = args.Has("--jobs") ? IntArg(*args.Get("--jobs"), "--jobs", 0, 4096) : 0;
  const bool quiet = args.Has("--quiet");
  align::AlignOptions ours;
  ours.rough.candidate_views =
      args.Has("--candidates") ? IntArg(*args.Get("--candidates"), "--candidates", 1, 60) : 3;
  if (auto c = args.Get("--correspondence")) {
    if (*c == "surface")
      ours.icp.correspondence = align::Correspondence::kSurface;
    else if (*c != "samples")
      throw UsageError{"--correspondence: expected samples or surface, got '" + *c + "'"};
  }
  if (args.Has("--roll-peaks")) ours.rough.roll_peaks_as_candidates = true;
  align::AlignOptions paper = ours;
  paper.rough.roll_peaks_as_candidates = false;
  paper.rough.candidate_views = 1;
  paper.rough.visible_centroid = false;
  paper.symmetry_turns = 0;
  paper.principal_axes_starts = false;
  // The previous default (selection by the trimmed mean distance): before/after in one run.
  align::AlignOptions previous = ours;
  previous.select_score = align::AlignOptions::SelectScore::kTrimmedMean;
  // The baselines' ICP: ours without the run-off guard, as before it (the guard cost the
  // principal-axes baseline a few Omega = 0 scans; the baselines get their better setting).
  align::IcpOptions baseline_icp = ours.icp;
  baseline_icp.max_offset_fraction = std::numeric_limits<double>::infinity();
  std::vector<std::string> methods = {"ours", "previous", "paper", "pca", "centroid"};
  if (auto m = args.Get("--methods")) methods = SplitString(*m, ',');
  auto wants = [&](const std::string& m) {
    return std::find(methods.begin(), methods.end(), m) != methods.end();
  };
  const std::optional<fs::path> open3d =
      args.Get("--open3d") ? std::optional<fs::path>(*args.Get("--open3d")) : std::nullopt;
  const std::optional<fs::path> pictures =
      args.Get("--pictures") ? std::optional<fs::path>(*args.Get("--pictures")) : std::nullopt;
  if (open3d && !fs::is_regular_file(*open3d))
    throw UsageError{"--open3d: no such program " + open3d->string()};
  if (!fs::is_regular_file(db_path)) ThrowInvalid("--db: no such release file " + db_path.string());

  const store::GraspDatabase db = store::GraspDatabase::Load(db_path, {.grasps = false});
  if (!db.has_codebook())
    ThrowInvalid(db_path.string() + ": the release has no codebook (capgrasp-build --stages all)");
  const Quantiser& quantiser = db.quantiser();
  const QueryCapOptions& qopts = db.query_options();

  // Models, prepared once (the database side: not part of an alignment's time).
  std::vector<store::ModelRecord> records = db.models();
  if (static_cast<int>(records.size()) > max_models) records.resize(max_models);
  std::vector<Entry> entries(records.size());
  EmbreeDevice device("threads=1");
  {
    Progress progress("prepare models", records.size(), quiet);
    ParallelFor(records.size(), jobs, [&](std::size_t i) {
      Entry& e = entries[i];
      const auto& r = records[i];
      e.id = r.model_id;
      e.name = r.name;
      e.class_name = r.class_name.value_or("");
      e.stats = r.stats;
      std::vector<Eigen::Vector3d> dirs(kNumViews, Eigen::Vector3d::Zero());
      e.mesh = std::make_shared<const Mesh>(db.mesh(r.model_id));
      for (const auto& v : db.views(r.model_id))
        if (v.view_index >= 0 && v.view_index < kNumViews) dirs[v.view_index] = v.direction;
      for (int v = 0; v < kNumViews; ++v)
        if (dirs[v].isZero())
          ThrowInvalid("model '" + r.name + "' lacks view " + std::to_string(v) +
                       " (run capgrasp-build --stages render)");
      const std::vector<Bag>& bags = db.bags(r.model_id);
      if (bags.empty())
        ThrowInvalid("model '" + r.name + "' has no view bags (run capgrasp-build --stages bags)");
      const auto t0 = Clock::now();
      e.model = align::PrepareModel(device, *e.mesh, e.stats, dirs, bags);
      e.prep_seconds = Since(t0);
      e.diameter = align::Diameter(e.model.samples.points);
      e.symmetry_score = align::SymmetryScore(e.model, e.diameter);
      e.symmetric = e.symmetry_score < 0.01;
      progress.Advance();
    });
    progress.Finish();
  }

  // Scans and same-model alignments.
  std::vector<Scan> scans;
  for (std::size_t i = 0; i < entries.size(); ++i)
    for (SolidAngle omega : omegas)
      for (int s = 0; s < scans_per; ++s)
        scans.push_back({static_cast<int>(i), omega, s, {}, {}, {}, 0});
  std::vector<std::vector<Outcome>> outcomes(scans.size());
  std::vector<char> scan_ok(scans.size(), 0);
  std::atomic<int> failed{0};
  {
    Progress progress("scan and align", scans.size(), quiet);
    ParallelFor(scans.size(), jobs, [&](std::size_t k) {
      Scan& s = scans[k];
      const Entry& e = entries[s.entry];
      const std::uint64_t seed = MixSeed((static_cast<std::uint64_t>(s.entry) << 24) ^
                                         (static_cast<std::uint64_t>(s.omega) << 16) ^ s.index);
      const Eigen::Isometry3d pose = RandomPose(seed);  // model -> world
      Mesh posed = *e.mesh;
      posed.Transform(Eigen::Affine3d(pose.matrix()));
      const EmbreeScene scene(device, posed);
      const Eigen::Vector3d centre = RandomDirection(seed ^ 0x5EED);
      const auto frames = RenderRingScan(
          scene, pose * e.stats.sphere_center, e.stats.sphere_radius_m, centre, s.omega, seed);
      try {
        const auto t0 = Clock::now();
        const ScanFrames scan = PrepareScanFrames(frames);
        const QueryCap q = BuildQueryCap(scan, quantiser, qopts);
        s.source = align::ScanSource(scan, q);
        s.source_seconds = Since(t0);
      } catch (const Error& err) {
        if (err.kind() != ErrorKind::kInvalidInput) throw;
        ++failed;  // nothing seen: counted, not aligned
        progress.Advance();
        return;
      }
      scan_ok[k] = 1;
      s.truth = pose.inverse();
      s.size = align::EstimateScanSize(s.source.points.points, s.source.center_direction);
      auto run = [&](const std::string& name, auto fn) {
        if (!wants(name)) return;
        const double c0 = ThreadCpu();
        const auto t0 = Clock::now();
        const align::AlignResult r = fn();
        Outcome o = FromResult(static_cast<int>(k), name, r, Since(t0), ThreadCpu() - c0);
        Score(o, s, e);
        outcomes[k].push_back(o);
      };
      run("ours", [&] { return align::Align(s.source, e.model, ours); });
      run("previous", [&] { return align::Align(s.source, e.model, previous); });
      run("paper", [&] { return align::Align(s.source, e.model, paper); });
      run("pca", [&] { return align::AlignPrincipalAxes(s.source, e.model, baseline_icp); });
      run("centroid", [&] { return align::AlignCentroid(s.source, e.model, baseline_icp); });
      progress.Advance();
    });
    progress.Finish();
  }

  // Open3D, as a subprocess over files (an optional dependency of this benchmark only).
  std::string open3d_note;
  if (open3d) {
    const fs::path dir =
        fs::temp_directory_path() / ("capgrasp-align-open3d-" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream list(dir / "pairs.txt");
    std::vector<char> model_written(entries.size(), 0);
    std::vector<std::size_t> listed;
    for (std::size_t k = 0; k < scans.size(); ++k) {
      if (!scan_ok[k]) continue;
      const Scan& s = scans[k];
      const Entry& e = entries[s.entry];
      const fs::path model_file = dir / ("model" + std::to_string(s.entry) + ".xyzn");
      if (!model_written[s.entry])
        WriteXyzn(model_file, align::Subsample(e.model.samples, 20000)), model_written[s.entry] = 1;
      const fs::path scan_file = dir / ("scan" + std::to_string(k) + ".xyzn");
      WriteXyzn(scan_file, s.source.points);
      list << scan_file.string() << ' ' << model_file.string() << ' ' << std::setprecision(9)
           << e.diameter / 40 << '\n';
      listed.push_back(k);
    }
    list.close();
    const std::string cmd = open3d->string() + " " + (dir / "pairs.txt").string() + " " +
                            (dir / "results.txt").string() + (quiet ? " 2>/dev/null" : "");
    if (!quiet) std::cerr << "running " << cmd << " (" << listed.size() << " pairs)\n";
    const int rc = std::system(cmd.c_str());
    std::ifstream res(dir / "results.txt");
    std::size_t got = 0;
    for (std::string line; std::getline(res, line);) {
      std::istringstream in(line);
      std::size_t idx;
      Eigen::Matrix4d m;
      double seconds;
      if (!(in >> idx)) continue;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) in >> m(r, c);
      in >> seconds;
      if (!in || idx >= listed.size()) continue;
      const std::size_t k = listed[idx];
      Outcome o;
      o.scan = static_cast<int>(k);
      o.method = "open3d";
      o.transform.matrix() = m;
      o.seconds = o.cpu_seconds = seconds;
      Score(o, scans[k], entries[scans[k].entry]);
      outcomes[k].push_back(o);
      ++got;
    }
    open3d_note = "open3d: " + std::to_string(got) + " of " + std::to_string(listed.size()) +
                  " pairs (exit " + std::to_string(rc) + ")";
    fs::remove_all(dir);
  }

  // Summary of the same-model runs.
  nlohmann::json out;
  out["dataset"] = {
      {"db", db_path.string()},
      {"models", entries.size()},
      {"scans_per_model_and_omega", scans_per},
      {"failed_scans", failed.load()},
      {"candidate_views", ours.rough.candidate_views},
      {"symmetric_models",
       std::count_if(entries.begin(), entries.end(), [](const Entry& e) { return e.symmetric; })},
      // Open or non-manifold models: their normals' sign is not trusted, the test is unsigned.
      {"unsigned_normal_models", std::count_if(entries.begin(), entries.end(), [](const Entry& e) {
         return !e.model.signed_normals;
       })}};
  // The query options implied by the release's parameters (GraspDatabase::query_options).
  out["query_options"] = {{"framing", FramingName(qopts.framing)},
                          {"canonical", nlohmann::json::parse(qopts.canonical.ToJson())},
                          {"sphere_distance_factor", qopts.sphere_distance_factor},
                          {"sift", nlohmann::json::parse(qopts.sift.ToJson())}};
  out["same_model"] = nlohmann::json::array();
  std::cout << "alignment on " << entries.size() << " models of " << db_path.filename().string()
            << ", " << scans_per << " scans per model and Omega, " << failed.load()
            << " scans saw nothing, " << out["dataset"]["unsigned_normal_models"].get<int>()
            << " models open (normal signs not used)\n";
  if (!open3d_note.empty()) std::cout << open3d_note << "\n";
  std::cout << std::left << std::setw(7) << "omega" << std::setw(10) << "method" << std::right
            << std::setw(7) << "scans" << std::setw(10) << "<0.1 d" << std::setw(12)
            << "ADD-S/d med" << std::setw(12) << "ADD-S mm md" << std::setw(12) << "rot deg md"
            << std::setw(11) << "ms median" << std::setw(10) << "ms p90" << std::setw(11)
            << "cpu ms md"
            << "\n";
  std::vector<std::string> all_methods = methods;
  if (open3d) all_methods.push_back("open3d");
  for (SolidAngle omega : omegas) {
    for (const std::string& m : all_methods) {
      std::vector<double> rel, adds, rot, ms, cpu;
      int success = 0;
      for (std::size_t k = 0; k < scans.size(); ++k) {
        if (!scan_ok[k] || scans[k].omega != omega) continue;
        for (const Outcome& o : outcomes[k]) {
          if (o.method != m) continue;
          rel.push_back(o.adds_rel);
          adds.push_back(o.adds * 1000);
          if (o.rot_deg >= 0) rot.push_back(o.rot_deg);
          ms.push_back(o.seconds * 1000);
          cpu.push_back(o.cpu_seconds * 1000);
          success += o.adds_rel < 0.1;
        }
      }
      if (rel.empty()) continue;
      const double share = static_cast<double>(success) / rel.size();
      std::cout << std::left << std::setw(7) << SolidAngleName(omega) << std::setw(10) << m
                << std::right << std::setw(7) << rel.size() << std::setw(10) << Fixed(share)
                << std::setw(12) << Fixed(Median(rel), 4) << std::setw(12) << Fixed(Median(adds), 2)
                << std::setw(12) << Fixed(Median(rot), 2) << std::setw(11) << Fixed(Median(ms), 1)
                << std::setw(10) << Fixed(Quantile(ms, 0.9), 1) << std::setw(11)
                << Fixed(Median(cpu), 1) << "\n";
      out["same_model"].push_back(
          {{"omega", SolidAngleName(omega)},
           {"method", m},
           {"scans", rel.size()},
           {"share_under_0.1_diameter", share},
           {"median_adds_over_diameter", Median(rel)},
           {"mean_adds_over_diameter", std::accumulate(rel.begin(), rel.end(), 0.0) / rel.size()},
           {"median_adds_mm", Median(adds)},
           {"asymmetric_scans", rot.size()},
           {"median_rotation_error_deg", Median(rot)},
           {"share_rotation_under_10_deg",
            rot.empty() ? 0.0
                        : std::count_if(rot.begin(), rot.end(), [](double r) { return r < 10; }) /
                              static_cast<double>(rot.size())},
           {"median_ms", Median(ms)},
           {"p90_ms", Quantile(ms, 0.9)},
           {"median_thread_cpu_ms", Median(cpu)}});
    }
  }
  // Scale estimates against the true bounding radius, and per-scan records.
  {
    std::map<std::string, std::vector<double>> ratio;
    std::vector<double> src_ms;
    nlohmann::json per = nlohmann::json::array();
    for (std::size_t k = 0; k < scans.size(); ++k) {
      if (!scan_ok[k]) continue;
      const Scan& s = scans[k];
      const Entry& e = entries[s.entry];
      const std::string o(SolidAngleName(s.omega));
      ratio[o + " sphere"].push_back(s.size.sphere_radius_m / e.stats.sphere_radius_m);
      ratio[o + " estimate"].push_back(s.size.estimate_m / e.stats.sphere_radius_m);
      src_ms.push_back(s.source_seconds * 1000);
      nlohmann::json j = {{"model", e.name},
                          {"class", e.class_name},
                          {"omega", o},
                          {"scan", s.index},
                          {"symmetric", e.symmetric},
                          {"symmetry_score", e.symmetry_score},
                          {"diameter_mm", e.diameter * 1000},
                          {"size_estimate_mm", s.size.estimate_m * 1000},
                          {"sphere_radius_mm", e.stats.sphere_radius_m * 1000},
                          {"points", s.source.points.size()},
                          {"icp_points", s.source.icp_points.size()}};
      for (const Outcome& oc : outcomes[k])
        j[oc.method] = {{"adds_mm", oc.adds * 1000},
                        {"adds_over_diameter", oc.adds_rel},
                        {"rotation_deg", oc.rot_deg},
                        {"ms", oc.seconds * 1000},
                        {"cpu_ms", oc.cpu_seconds * 1000},
                        {"rms_mm", oc.rms * 1000},
                        {"inlier_fraction", oc.inlier},
                        {"overlap", oc.overlap},
                        {"view", oc.view},
                        {"iterations", oc.iterations},
                        {"rough_ms", oc.rough_ms},
                        {"icp_ms", oc.icp_ms}};
      per.push_back(j);
    }
    out["scans"] = per;
    std::cout << "scan size / true bounding radius (median [p10, p90]):";
    for (auto& [k, v] : ratio) {
      std::cout << "  " << k << " " << Fixed(Median(v), 2) << " [" << Fixed(Quantile(v, 0.1), 2)
                << ", " << Fixed(Quantile(v, 0.9), 2) << "]";
      out["scale"][k] = {
          {"median", Median(v)}, {"p10", Quantile(v, 0.1)}, {"p90", Quantile(v, 0.9)}};
    }
    std::cout << "\nscan preparation (query cap, points, normals): median "
              << Fixed(Median(src_ms), 1) << " ms\n";
    out["scan_preparation_median_ms"] = Median(src_ms);
    // Once per database model (a server keeps it), not part of any alignment's time.
    std::vector<double> prep_ms;
    for (const Entry& e : entries) prep_ms.push_back(e.prep_seconds * 1000);
    std::cout << "model preparation (samples, k-d tree and seed grid, Embree scene; once per "
                 "model): median "
              << Fixed(Median(prep_ms), 1) << " ms\n";
    out["model_preparation_median_ms"] = Median(prep_ms);
  }

  // Different models of one class.
  struct Pair {
    std::size_t scan;
    int target;
    double ours, best, pca, centroid, ours_ms, exhaustive_ms;
    Eigen::Isometry3d t;
  };
  std::vector<Pair> pairs;
  if (different > 0) {
    for (std::size_t k = 0; k < scans.size(); ++k) {
      const Scan& s = scans[k];
      if (!scan_ok[k] || s.omega != SolidAngle::kPi || s.index >= different) continue;
      const std::string& cls = entries[s.entry].class_name;
      if (cls.empty()) continue;
      int targets = 0;
      for (std::size_t j = 0; j < entries.size() && targets < different_targets; ++j)
        if (static_cast<int>(j) != s.entry && entries[j].class_name == cls)
          pairs.push_back({k, static_cast<int>(j), 0, 0, 0, 0, 0, 0, {}}), ++targets;
    }
    Progress progress("different models", pairs.size(), quiet);
    const auto rotations = align::AxisRotations();
    ParallelFor(pairs.size(), jobs, [&](std::size_t i) {
      Pair& p = pairs[i];
      const AlignSource& src = scans[p.scan].source;
      const AlignModel& m = entries[p.target].model;
      auto dist = [&](const Eigen::Isometry3d& t) {
        return align::SurfaceDistance(src.icp_points.points, m, t);
      };
      auto t0 = Clock::now();
      const align::AlignResult r = align::Align(src, m, ours);
      p.ours_ms = Since(t0) * 1000;
      p.t = r.transform;
      p.ours = dist(r.transform);
      t0 = Clock::now();
      double best = p.ours;
      for (const Eigen::Matrix3d& rot : rotations) {
        Eigen::Isometry3d init = Eigen::Isometry3d::Identity();
        init.linear() = rot;
        init.translation() = m.center_of_mass - rot * src.centroid;
        best = std::min(best, dist(align::Icp(src.icp_points, m, init, ours.icp).transform));
      }
      p.exhaustive_ms = Since(t0) * 1000 + p.ours_ms;
      p.best = best;
      p.pca = dist(align::AlignPrincipalAxes(src, m, baseline_icp).transform);
      p.centroid = dist(align::AlignCentroid(src, m, baseline_icp).transform);
      progress.Advance();
    });
    progress.Finish();
    if (!pairs.empty()) {
      std::vector<double> ratio, oms, ems;
      int within = 0, pca_within = 0, cen_within = 0;
      for (const Pair& p : pairs) {
        ratio.push_back(p.ours / p.best);
        within += p.ours <= 1.1 * p.best;
        pca_within += p.pca <= 1.1 * p.best;
        cen_within += p.centroid <= 1.1 * p.best;
        oms.push_back(p.ours_ms);
        ems.push_back(p.exhaustive_ms);
      }
      const double n = static_cast<double>(pairs.size());
      std::cout << "different models of one class, Omega = pi: " << pairs.size()
                << " scan-model pairs; ours within 10% of the"
                << " exhaustive best: " << Fixed(within / n) << " (pca " << Fixed(pca_within / n)
                << ", centroid " << Fixed(cen_within / n) << "); distance ours / best median "
                << Fixed(Median(ratio)) << " p90 " << Fixed(Quantile(ratio, 0.9)) << "; time ours "
                << Fixed(Median(oms), 1) << " ms, exhaustive " << Fixed(Median(ems), 1)
                << " ms (medians)\n";
      out["different_model"] = {{"pairs", pairs.size()},
                                {"share_ours_within_10pct_of_best", within / n},
                                {"share_pca_within_10pct", pca_within / n},
                                {"share_centroid_within_10pct", cen_within / n},
                                {"median_ratio_ours_over_best", Median(ratio)},
                                {"p90_ratio", Quantile(ratio, 0.9)},
                                {"median_ours_ms", Median(oms)},
                                {"median_exhaustive_ms", Median(ems)}};
    }
  }

  // Pictures: a success at Omega = pi, one at Omega = 0 (or the worst pi case), one different-model
  // case.
  if (pictures) {
    fs::create_directories(*pictures);
    auto pick = [&](SolidAngle omega) -> std::optional<std::pair<std::size_t, Outcome>> {
      for (std::size_t k = 0; k < scans.size(); ++k)
        if (scan_ok[k] && scans[k].omega == omega && !entries[scans[k].entry].symmetric)
          for (const Outcome& o : outcomes[k])
            if (o.method == "ours" && o.adds_rel < 0.05) return std::pair{k, o};
      return std::nullopt;
    };
    int written = 0;
    for (SolidAngle omega : {SolidAngle::kPi, SolidAngle::k0}) {
      if (auto hit = pick(omega)) {
        const Scan& s = scans[hit->first];
        const fs::path p =
            *pictures / ("same_model_omega_" +
                         std::string(SolidAngleName(omega) == "pi" ? "pi" : "0") + ".png");
        WriteOverlay(p, entries[s.entry], s.source, hit->second.transform, "");
        std::cout << "picture " << p.string() << ": scan of " << entries[s.entry].name << ", ADD-S "
                  << Fixed(hit->second.adds * 1000, 1) << " mm\n";
        ++written;
      }
    }
    if (!pairs.empty()) {
      const auto it =
          std::min_element(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
            return std::abs(a.ours / a.best - 1) + (a.ours > 0.01) <
                   std::abs(b.ours / b.best - 1) + (b.ours > 0.01);
          });
      const Scan& s = scans[it->scan];
      const fs::path p = *pictures / "different_model.png";
      WriteOverlay(p, entries[it->target], s.source, it->t, "");
      std::cout << "picture " << p.string() << ": scan of " << entries[s.entry].name << " on "
                << entries[it->target].name << ", surface distance " << Fixed(it->ours * 1000, 2)
                << " mm (best " << Fixed(it->best * 1000, 2) << ")\n";
    }
  }

  {
    std::ofstream f(json_path);
    f << std::setw(2) << out << "\n";
    if (!f) ThrowIo("cannot write " + json_path.string());
  }
  std::cout << "wrote " << json_path.string() << "\n";
  return 0;
}

}  // namespace capgrasp::eval_cli
