#include "capgrasp/features/codebook.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <random>
#include <sstream>

#include "capgrasp/util/error.h"
#include "capgrasp/util/json_fields.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/views/viewpoints.h"

namespace capgrasp {
namespace {

double Uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double Dist2(const float* a, const float* b, int d) {
  double s = 0;
  for (int c = 0; c < d; ++c) {
    const double x = static_cast<double>(a[c]) - b[c];
    s += x * x;
  }
  return s;
}

// Mean of each cluster (labels in [0, k)); an empty cluster keeps `fallback`'s row.
FloatRows Means(const FloatRows& points,
                const std::vector<int>& labels,
                int k,
                const FloatRows* fallback,
                std::vector<std::size_t>* counts) {
  const int d = points.cols;
  std::vector<double> sum(static_cast<std::size_t>(k) * d, 0.0);
  counts->assign(static_cast<std::size_t>(k), 0);
  for (std::size_t i = 0; i < points.rows; ++i) {
    const int l = labels[i];
    CAPGRASP_CHECK(l >= 0 && l < k, "cluster label out of range");
    ++(*counts)[l];
    const float* p = points.row(i);
    double* s = sum.data() + static_cast<std::size_t>(l) * d;
    for (int c = 0; c < d; ++c) s[c] += p[c];
  }
  FloatRows out(static_cast<std::size_t>(k), d);
  for (int l = 0; l < k; ++l) {
    float* o = out.row(l);
    if ((*counts)[l] == 0) {
      if (fallback) std::copy(fallback->row(l), fallback->row(l) + d, o);
      continue;
    }
    const double inv = 1.0 / static_cast<double>((*counts)[l]);
    for (int c = 0; c < d; ++c)
      o[c] = static_cast<float>(sum[static_cast<std::size_t>(l) * d + c] * inv);
  }
  return out;
}

}  // namespace

std::string_view CodebookMethodName(CodebookMethod method) {
  switch (method) {
    case CodebookMethod::kAffinityPropagation:
      return "affinity_propagation";
    case CodebookMethod::kKMeans:
      return "kmeans";
  }
  ThrowInvalid("unknown CodebookMethod " + std::to_string(static_cast<int>(method)));
}

CodebookMethod ParseCodebookMethod(std::string_view name) {
  if (name == "affinity_propagation") return CodebookMethod::kAffinityPropagation;
  if (name == "kmeans") return CodebookMethod::kKMeans;
  ThrowInvalid("unknown codebook method '" + std::string(name) +
               "' (expected affinity_propagation or kmeans)");
}

std::string_view TrainingSelectionName(TrainingSelection selection) {
  switch (selection) {
    case TrainingSelection::kObbFaceViews:
      return "obb_faces";
    case TrainingSelection::kAllViews:
      return "all";
  }
  ThrowInvalid("unknown TrainingSelection " + std::to_string(static_cast<int>(selection)));
}

void CodebookOptions::Validate() const {
  auto bad = [](const std::string& field, double v, const char* want) {
    std::ostringstream os;
    os << "CodebookOptions." << field << " = " << v << ": must be " << want;
    ThrowInvalid(os.str());
  };
  if (target_words < 1) bad("target_words", target_words, ">= 1");
  if (knn < 1) bad("knn", knn, ">= 1");
  if (!(damping >= 0.5 && damping < 1.0)) bad("damping", damping, "in [0.5, 1)");
  if (max_iterations < 1) bad("max_iterations", max_iterations, ">= 1");
  if (convergence_iterations < 1) bad("convergence_iterations", convergence_iterations, ">= 1");
  if (!(tolerance >= 0 && tolerance < 1)) bad("tolerance", tolerance, "in [0, 1)");
  if (max_preference_runs < 1) bad("max_preference_runs", max_preference_runs, ">= 1");
  if (probe_window < 0) bad("probe_window", probe_window, ">= 0");
  if (!(preference_subsample >= 0 && preference_subsample < 1))
    bad("preference_subsample", preference_subsample, "in [0, 1)");
  CodebookMethodName(method);
  TrainingSelectionName(training);
}

CodebookOptions CodebookOptions::FromJson(const std::string& json, const std::string& where) {
  const nlohmann::json j = ParseJsonObject(json, where);
  JsonFields f(j, where);
  CodebookOptions o;
  o.method = ParseCodebookMethod(f.Get<std::string>("method"));
  o.target_words = f.Get<int>("target_words");
  const std::string training = f.Get<std::string>("training");
  if (training == TrainingSelectionName(TrainingSelection::kObbFaceViews))
    o.training = TrainingSelection::kObbFaceViews;
  else if (training == TrainingSelectionName(TrainingSelection::kAllViews))
    o.training = TrainingSelection::kAllViews;
  else
    ThrowInvalid(f.Path("training") + ": unknown training selection '" + training + "'");
  o.seed = f.Get<std::uint64_t>("seed");
  // Releases recorded before the budget trained on every feature.
  o.max_training_features =
      f.Has("max_training_features") ? f.Get<std::size_t>("max_training_features") : 0;
  if (const int dims = f.Get<int>("dims"); dims != kSiftDims)
    ThrowInvalid(f.Path("dims") + ": " + std::to_string(dims) + ", this build reads " +
                 std::to_string(kSiftDims));
  o.max_iterations = f.Get<int>("max_iterations");
  if (o.method == CodebookMethod::kAffinityPropagation) {
    o.knn = f.Get<int>("knn");
    if (const auto s = f.Get<std::string>("knn_search"); s != "exact")
      ThrowInvalid(f.Path("knn_search") + ": unknown search '" + s + "'");
    o.damping = f.Get<double>("damping");
    o.convergence_iterations = f.Get<int>("convergence_iterations");
    o.tolerance = f.Get<double>("tolerance");
    o.max_preference_runs = f.Get<int>("max_preference_runs");
    o.warm_start = f.Get<bool>("warm_start");
    o.probe_window = f.Get<int>("probe_window");
    o.preference_subsample = f.Get<double>("preference_subsample");
  } else if (const auto init = f.Get<std::string>("init"); init != "kmeans++") {
    ThrowInvalid(f.Path("init") + ": unknown initialisation '" + init + "'");
  }
  f.Done();
  o.Validate();
  return o;
}

std::string CodebookOptions::ToJson() const {
  nlohmann::json j;
  j["method"] = std::string(CodebookMethodName(method));
  j["target_words"] = target_words;
  j["training"] = std::string(TrainingSelectionName(training));
  j["seed"] = seed;
  j["dims"] = kSiftDims;
  j["max_training_features"] = max_training_features;
  if (method == CodebookMethod::kAffinityPropagation) {
    j["knn"] = knn;
    j["knn_search"] = "exact";
    j["damping"] = damping;
    j["max_iterations"] = max_iterations;
    j["convergence_iterations"] = convergence_iterations;
    j["tolerance"] = tolerance;
    j["max_preference_runs"] = max_preference_runs;
    j["warm_start"] = warm_start;
    j["probe_window"] = probe_window;
    j["preference_subsample"] = preference_subsample;
  } else {
    j["max_iterations"] = max_iterations;
    j["init"] = "kmeans++";
  }
  return j.dump();
}

std::vector<int> TrainingViews(const Eigen::Matrix3d& obb_axes) {
  std::vector<int> out;
  for (int c = 0; c < 3; ++c) {
    const Eigen::Vector3d axis = obb_axes.col(c);
    if (!axis.allFinite() || axis.norm() <= 0)
      ThrowInvalid("TrainingViews: bounding-box axis " + std::to_string(c) +
                   " is zero or not finite");
    for (const Eigen::Vector3d& dir : {Eigen::Vector3d(axis), Eigen::Vector3d(-axis)}) {
      const int v = NearestView(dir);
      if (std::find(out.begin(), out.end(), v) == out.end()) out.push_back(v);
    }
  }
  return out;
}

FloatRows ClusterMeans(const FloatRows& points,
                       std::vector<int>* labels,
                       const std::vector<std::uint32_t>& exemplars,
                       int jobs) {
  CAPGRASP_CHECK(labels->size() == points.rows, "ClusterMeans: one label per point");
  const int k = static_cast<int>(exemplars.size());
  CAPGRASP_CHECK(k >= 1, "ClusterMeans: at least one exemplar");
  std::vector<std::size_t> missing;
  for (std::size_t i = 0; i < points.rows; ++i)
    if ((*labels)[i] < 0) missing.push_back(i);
  FloatRows ex(static_cast<std::size_t>(k), points.cols);
  for (int c = 0; c < k; ++c)
    std::copy(points.row(exemplars[c]), points.row(exemplars[c]) + points.cols, ex.row(c));
  if (!missing.empty()) {
    FloatRows q(missing.size(), points.cols);
    for (std::size_t t = 0; t < missing.size(); ++t)
      std::copy(points.row(missing[t]), points.row(missing[t]) + points.cols, q.row(t));
    std::vector<int> nearest;
    NearestCentres(q, ex, jobs, &nearest, nullptr);
    for (std::size_t t = 0; t < missing.size(); ++t) (*labels)[missing[t]] = nearest[t];
  }
  std::vector<std::size_t> counts;
  return Means(points, *labels, k, &ex, &counts);
}

KMeansResult KMeans(const FloatRows& points, int k, const KMeansOptions& options) {
  const std::size_t n = points.rows;
  if (k < 1 || static_cast<std::size_t>(k) > n)
    ThrowInvalid("KMeans: k = " + std::to_string(k) + " must be in [1, " + std::to_string(n) + "]");
  if (options.max_iterations < 1)
    ThrowInvalid("KMeansOptions.max_iterations = " + std::to_string(options.max_iterations) +
                 ": must be >= 1");
  const int d = points.cols;
  const int jobs = options.jobs > 0 ? options.jobs : HardwareJobs();
  std::mt19937_64 rng(options.seed);
  KMeansResult out;
  out.centres = FloatRows(static_cast<std::size_t>(k), d);
  // k-means++ seeding.
  std::vector<double> d2(n, std::numeric_limits<double>::infinity());
  std::size_t pick = static_cast<std::size_t>(Uniform(rng) * n) % n;
  constexpr std::size_t kChunk = 4096;
  for (int c = 0; c < k; ++c) {
    std::copy(points.row(pick), points.row(pick) + d, out.centres.row(c));
    const float* centre = out.centres.row(c);
    ParallelFor((n + kChunk - 1) / kChunk, jobs, [&](std::size_t b) {
      const std::size_t i1 = std::min(n, (b + 1) * kChunk);
      for (std::size_t i = b * kChunk; i < i1; ++i)
        d2[i] = std::min(d2[i], Dist2(points.row(i), centre, d));
    });
    if (c + 1 == k) break;
    double total = 0;
    for (double v : d2) total += v;
    if (total <= 0) {  // every point coincides with a centre: take the next unused index
      pick = (pick + 1) % n;
      continue;
    }
    double u = Uniform(rng) * total;
    pick = n - 1;
    for (std::size_t i = 0; i < n; ++i) {
      u -= d2[i];
      if (u < 0 && d2[i] > 0) {
        pick = i;
        break;
      }
    }
  }
  // Lloyd iterations.
  out.labels.assign(n, -1);
  std::vector<int> labels;
  std::vector<double> dist;
  std::vector<std::size_t> counts;
  for (int it = 1; it <= options.max_iterations; ++it) {
    NearestCentres(points, out.centres, jobs, &labels, &dist);
    out.iterations = it;
    const bool same = labels == out.labels;
    out.labels = labels;
    out.inertia = 0;
    for (double v : dist) out.inertia += v;
    if (same) {
      out.converged = true;
      break;
    }
    FloatRows next = Means(points, out.labels, k, &out.centres, &counts);
    // Re-seed emptied clusters with the farthest points (largest distance first).
    std::vector<std::size_t> order;
    for (int c = 0; c < k; ++c) {
      if (counts[c] != 0) continue;
      if (order.empty()) {
        order.resize(n);
        for (std::size_t i = 0; i < n; ++i) order[i] = i;
        std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
          return dist[a] > dist[b];
        });
      }
      const std::size_t i = order.front();
      order.erase(order.begin());
      std::copy(points.row(i), points.row(i) + d, next.row(c));
      dist[i] = 0;
    }
    out.centres = std::move(next);
  }
  return out;
}

Codebook BuildCodebook(std::span<const std::uint8_t> descriptors,
                       const CodebookOptions& options,
                       Progress* progress) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  if (descriptors.size() % kSiftDims != 0)
    ThrowInvalid("BuildCodebook: " + std::to_string(descriptors.size()) +
                 " bytes is not a whole number of 128-byte descriptors");
  std::vector<std::uint8_t> drawn;
  const std::size_t offered = descriptors.size() / kSiftDims;
  if (options.max_training_features > 0 && offered > options.max_training_features) {
    // A seeded draw without replacement, kept in the input's order.
    std::vector<std::size_t> rows(offered);
    std::iota(rows.begin(), rows.end(), std::size_t{0});
    std::mt19937_64 rng(options.seed ^ 0x5452414953ULL);
    for (std::size_t i = 0; i < options.max_training_features; ++i)
      std::swap(rows[i], rows[i + rng() % (offered - i)]);
    rows.resize(options.max_training_features);
    std::sort(rows.begin(), rows.end());
    drawn.reserve(rows.size() * kSiftDims);
    for (std::size_t r : rows)
      drawn.insert(drawn.end(),
                   descriptors.begin() + static_cast<std::ptrdiff_t>(r * kSiftDims),
                   descriptors.begin() + static_cast<std::ptrdiff_t>((r + 1) * kSiftDims));
    descriptors = drawn;
  }
  FloatRows points = FloatRows::FromBytes(descriptors, kSiftDims);
  if (points.rows < static_cast<std::size_t>(options.target_words))
    ThrowInvalid(
        "BuildCodebook: " + std::to_string(points.rows) +
        " training features, fewer than target_words = " + std::to_string(options.target_words));
  Codebook cb;
  cb.method = options.method;
  cb.parameters_json = options.ToJson();
  cb.stats.training_features = points.rows;
  if (options.method == CodebookMethod::kKMeans) {
    KMeansResult km = KMeans(
        points,
        options.target_words,
        {.max_iterations = options.max_iterations, .seed = options.seed, .jobs = options.jobs});
    cb.words = std::move(km.centres);
    cb.stats.iterations = km.iterations;
    cb.stats.converged = km.converged;
  } else {
    const auto knn_start = std::chrono::steady_clock::now();
    KnnLists knn = KNearest(points, options.knn, options.jobs, progress);
    cb.stats.knn_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - knn_start).count();
    PreferenceSearchResult res =
        SearchPreference(SparseSimilarity::FromKnn(std::move(knn)),
                         {.target_clusters = options.target_words,
                          .tolerance = options.tolerance,
                          .max_runs = options.max_preference_runs,
                          .warm_start = options.warm_start,
                          .probe_window = options.probe_window,
                          .subsample = options.preference_subsample,
                          .subsample_seed = options.seed},
                         {.damping = options.damping,
                          .max_iterations = options.max_iterations,
                          .convergence_iterations = options.convergence_iterations,
                          .seed = options.seed,
                          .jobs = options.jobs,
                          .pool = options.pool},
                         progress);
    cb.stats.iterations = res.best.iterations;
    cb.stats.converged = res.best.converged;
    cb.stats.preference = res.best.preference;
    cb.stats.preference_runs = static_cast<int>(res.runs.size());
    cb.stats.unlabelled = res.best.unlabelled;
    cb.search_log = {res.runs, res.subsample_runs, res.subsample_points};
    cb.words = ClusterMeans(points, &res.best.labels, res.best.exemplars, options.jobs);
  }
  cb.stats.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return cb;
}

Quantiser::Quantiser(const Codebook& codebook) : packed_(codebook.words) {}

std::vector<int> Quantiser::Nearest(std::span<const std::uint8_t> descriptors, int jobs) const {
  const int d = packed_.centres().cols;
  if (descriptors.size() % static_cast<std::size_t>(d) != 0)
    ThrowInvalid("Quantise: " + std::to_string(descriptors.size()) +
                 " bytes is not a whole number of " + std::to_string(d) + "-byte descriptors");
  std::vector<int> out;
  if (descriptors.empty()) return out;
  packed_.Nearest(FloatRows::FromBytes(descriptors, d), jobs, &out, nullptr);
  return out;
}

std::vector<int> Quantise(const Codebook& codebook,
                          std::span<const std::uint8_t> descriptors,
                          int jobs) {
  return Quantiser(codebook).Nearest(descriptors, jobs);
}

}  // namespace capgrasp
