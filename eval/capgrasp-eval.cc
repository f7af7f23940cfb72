// capgrasp-eval: accuracy experiments over a release (issue 3, items 6 and 7).
//
//   capgrasp-eval retrieval --db FILE --classes FILE.cla --mode capset|scan|baselines
//                           --json OUT.json --plot OUT.png [options]
//   capgrasp-eval --help
//
// Exit status: 0 on success, 2 for bad usage or input (stderr says what), 1 for other failures.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "alignment_eval.h"
#include "capgrasp/align/aligner.h"
#include "capgrasp/align/fit_priors.h"
#include "capgrasp/align/verify.h"
#include "capgrasp/eval/d2.h"
#include "capgrasp/eval/plot.h"
#include "capgrasp/eval/psb_matrix.h"
#include "capgrasp/eval/retrieval_measures.h"
#include "capgrasp/eval/zernike.h"
#include "capgrasp/features/bag.h"
#include "capgrasp/features/codebook.h"
#include "capgrasp/features/sift.h"
#include "capgrasp/features/weighted_distance.h"
#include "capgrasp/geometry/mesh.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/plan/release_reader.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/query/scan_cap.h"
#include "capgrasp/release/sources.h"
#include "capgrasp/store/grasp_database.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/parallel.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/strings.h"
#include "capgrasp/views/camera.h"
#include "capgrasp/views/embree_scene.h"
#include "capgrasp/views/model_views.h"
#include "capgrasp/views/sensor.h"
#include "capgrasp/views/viewpoints.h"
#include "grasping_eval.h"
#include "repair_eval.h"

namespace {

namespace fs = std::filesystem;
using capgrasp::SolidAngle;
using capgrasp::eval::RetrievalResult;

constexpr const char* kUsage = R"(usage:
  capgrasp-eval retrieval --db RELEASE --classes FILE.cla --mode capset|scan|baselines
                          --json OUT.json --plot OUT.png
                          [--omega LIST] [--keep-own-model] [--baselines zernike,d2|none]
                          [--scan-centres N] [--scan-cameras ring|cap|lattice]
                          [--scan-noise on|off|structured-light|harsh]
                          [--scan-camera sensor|database|builder-views] [--scan-radius-m R]
                          [--query capset|single-cap] [--scan-pictures DIR]
                          [--framing sphere|silhouette] [--variants LIST] [--jobs N] [--quiet]
                          [--distances PREFIX] [--scan-pose faces|random]
                          [--hub-priors release|scans]
  capgrasp-eval --help

Shape-retrieval benchmark of the seed paper's Figure 2 on a classified collection: nearest
neighbour, first and second tier, E-measure (top 32), DCG and precision at 20 recall levels
(psbTable / psbPlot definitions, shared/reference/retrieval-evaluation.md), micro-averaged over
the queries (macro in the JSON too). Classes of 2 or fewer members give no queries.

  --db          the release (capgrasp-build); CapSet modes need its view bags
                (capgrasp-build --stages features,codebook,bags)
  --classes     PSB .cla file; its ids are matched to the release's model names (a name equal to
                the id, or a letter prefix plus the id, as CAPOD's m12 for id 12)
  --mode        capset: every model's CapSet against every other model's (eq. 2), the paper's
                        Figure 2; the query's own model is excluded from its ranking
                scan:   query caps built from simulated sensor views of each model (640 x 480,
                        fx = fy = 525 px, 0.5 to 1.0 m away, sensor noise): a camera at the
                        centre direction and a ring on the cap boundary of the given Omega, for
                        each of the model's 6 oriented-bounding-box face directions (one query
                        each), searched against the other models' CapSets (eq. 1)
                baselines: only the full-model baselines (needs meshes only)
  --omega       comma-separated subset of 0,pi/3,pi,2pi,4pi (default: all five)
  --keep-own-model  keep the query's own model in its ranking as a retrievable relevant item
                (psbPlot's USE_QUERY counting); default: left out
  --baselines   full-model baselines, zernike (3D Zernike, order 20, 64^3 shell) and/or d2 (D2
                shape distribution); default zernike,d2 ; none to skip. They are emitted once,
                with omega "4pi" and mode "full_model"
  --scan-centres  scan mode and --query single-cap: how many of the 6 bounding-box face
                directions to use (1..6, default 6)
  --scan-cameras  scan mode: ring (default: the centre and 3-4 cameras on the cap's boundary)
                or cap (as many cameras as the database cap has views, in its layout, turned
                onto the centre direction) or lattice (a diagnostic: at the model's own stored
                view directions, the members of the cap around the lattice view nearest the
                centre direction: the database cap's exact views)
  --scan-noise  scan mode: the sensor model, structured-light (default; also "on": a
                structured-light camera, views/sensor.h) or harsh (independent per-pixel noise,
                the model before), or off (a diagnostic: an ideal sensor)
  --scan-pose   scan mode: faces (default: the object as stored, the scan centres its
                bounding-box face directions) or random (the object turned by a random
                rotation, seeded by model, and the centres random directions: off the
                database's lattice)
  --scan-camera scan mode: sensor (default, the benchmark's camera above), or diagnostics of
                the scan ladder: database (the builder's camera: its view resolution, 3
                bounding radii from the model's true bounding sphere, that sphere's field of
                view; depth in millimetres, noise per --scan-noise, through the same query-cap
                function as sensor scans) or builder-views (the builder's own view function
                and 8-bit framing, SIFT and quantisation, no query-cap function: with
                --scan-cameras lattice it reproduces the stored caps, counted in the note)
  --scan-radius-m  scan mode, a diagnostic: every model scaled to this bounding radius (metres)
                before it is scanned (default: the release's size; unitless meshes outside
                2-45 cm go to 15 cm for the sensor); at 1 m the sensor's millimetre depth
                steps are negligible against the 8-bit levels (2R / 254)
  --scan-pictures  scan mode, for looking at the queries: the canonical 8-bit views of the
                first 4 models' first centre direction are written to DIR as PNG
                (m<i>_<omega>_v<j>.png; pi/3 is written pi_3)
  --query       capset mode: capset (default, eq. 2: the whole CapSet is the query) or
                single-cap (a diagnostic, the scan ladder's step a1: ONE stored cap of the
                query's model, at the lattice view nearest each of the --scan-centres scan
                centre directions, against every CapSet, eq. 1; no sensor)
  --variants    CapSet variants beyond the paper, measured beside it in the same run (the
                paper's method always runs first, variant "paper"): a comma-separated list of
                tokens joined by '+': minvM (a cap keeps only the words of at least M of its
                views), minfF (... of at least a share F of its views, rounded up: 0.05 keeps
                words of 3 of a 4pi cap's 60 views, 2 of a 2pi cap's 30, every word of
                smaller caps), idf (words weighted log(N / n) over the N database caps
                searched, n of which hold the word (0 for words in none), in a weighted
                Jaccard: the caps at the search's Omega after minvM / minfF;
                features/weighted_distance.h), verifyK (scan mode: the bag's top K, the own
                model left out,
                re-ranked by the scan's fit to each after a quick alignment, align/verify.h,
                its defaults: the fit of both directions at 16 px plus the bag distance;
                vbagW the bag distance's weight (default 1), vvisP the reverse fit's pixels
                (0: scan to model only), vturnsN the principal-frame turns of each start (0,
                1, 4, 24), vfitN the fit points, vviewsN the rough stage's views, vrefineN
                the short ICP's iterations, vrevW the reverse fit's weight (default 1), vcapF
                both terms' cap as a share of the model's radius (default 0.05), vhubL each
                model's score lowered by L times its mean score over the other models'
                scans (hub correction; the own model's scans left out; the scans: the
                release's priors stage, see --hub-priors), vhubzL its score raised by L
                times its z-score among those; the note gives the re-rank's CPU time per
                query).
                Options that lost (docs/results.md, "What we tried") are no longer tokens.
                Example: idf,minf0.05+idf,verify20,verify40+vvis32
  --hub-priors  scan mode, the vhub variants' priors: release (default: the release's priors
                stage, at each scan's estimated Omega, as the query server uses them) or
                scans (this run's scans of the other models)
  --framing     scan mode: canonical framing of the release's views, when its parameters do
                not record it (default: from the release, else silhouette)
  --distances   also write each record's distance matrix in the Princeton Shape Benchmark's
                binary format (N x N float32, row-major, rows and columns in the .cla order,
                no header; its psbTable tool scores it) to PREFIX.KIND.OMEGA.VARIANT.matrix,
                KIND capset, single-cap, scan, zernike or d2, OMEGA with '/' as '_'; with
                several scan centres one file per centre (.cK before .matrix). Verified
                queries' top K stand below every bag distance, in their verified order
  --jobs        threads (default: all)
  --quiet       no progress on stderr

Output: a table on stdout (method, mode, omega, nn, ft, st, e, dcg, P at recall 0.05), the JSON
{"records": [{"method", "mode", "omega", "nn", "first_tier", "second_tier", "e_measure", "dcg",
"precision_at_recall": [20 values], "recall_at_k": {"1", "5", "10", "20", "40"}, "own_model",
"queries", "variant", "query", "macro": {...}}], ...} ("recall_at_k": the share of queries with
a model of their class among the first K; "query": capset, single-cap, or "scan CAMERA LAYOUT
noise MODEL|off") and a PNG of
the precision-recall curves (one per Omega plus the baselines).
)";

using capgrasp::IntArg;
using capgrasp::UsageError;
using Args = capgrasp::CliArgs;

// ---------------------------------------------------------------------------------------------
// The collection: .cla members found in the release, in .cla order.

struct Item {
  std::string id;  // .cla model id
  std::string class_name;
  std::int64_t model_id;  // in the release
  std::string model_name;
};

// A release model name for a .cla id: equal, or a letter prefix plus the id (CAPOD m12 <- 12).
bool NameMatchesId(const std::string& name, const std::string& id) {
  if (name == id) return true;
  if (name.size() <= id.size() || name.compare(name.size() - id.size(), id.size(), id) != 0)
    return false;
  for (std::size_t i = 0; i + id.size() < name.size(); ++i) {
    if (!std::isalpha(static_cast<unsigned char>(name[i]))) return false;
  }
  return true;
}

std::vector<Item> MatchItems(const capgrasp::store::GraspDatabase& db,
                             const fs::path& cla,
                             std::vector<std::string>* missing) {
  const capgrasp::release::Classification classes = capgrasp::release::ReadClassification(cla);
  const std::vector<capgrasp::store::ModelRecord>& models = db.models();
  std::map<std::string, const capgrasp::store::ModelRecord*> by_name;
  for (const auto& m : models) by_name[m.name] = &m;
  std::vector<Item> items;
  std::set<std::int64_t> used;
  for (const auto& [id, cls] : classes.members) {
    const capgrasp::store::ModelRecord* hit = nullptr;
    if (auto it = by_name.find(id); it != by_name.end()) {
      hit = it->second;
    } else {
      for (const auto& m : models) {
        if (NameMatchesId(m.name, id)) {
          if (hit) {
            throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                                  cla.string() + ": id '" + id + "' matches models '" + hit->name +
                                      "' and '" + m.name + "'");
          }
          hit = &m;
        }
      }
    }
    if (!hit || used.count(hit->model_id)) {
      missing->push_back(id);
      continue;
    }
    used.insert(hit->model_id);
    items.push_back({id, cls, hit->model_id, hit->name});
  }
  return items;
}

// ---------------------------------------------------------------------------------------------
// Records of the run.

struct Record {
  std::string method;  // capset, zernike, d2
  std::string mode;    // capset, scan, full_model
  std::string omega;   // 0, pi/3, pi, 2pi, 4pi
  RetrievalResult result;
  std::string note;
  std::string variant = "paper";  // CapSet variant (--variants); "paper" = the seed paper's
  // What the query was (the scan ladder): "capset" (eq. 2), "single-cap" (one stored cap, eq.
  // 1), "scan <camera> <layout> noise MODEL|off"; empty for the full-model baselines.
  std::string query;
  // Row-major queries x models, each query's distance to every model as ranked (--distances);
  // verified scan queries: the verified top K below every bag distance, in their order.
  std::vector<double> distances;
};

// ---------------------------------------------------------------------------------------------
// Variants of the CapSet method beyond the paper (--variants), measured in the same run.
// A variant is tokens joined by '+': paper (none), minvM (a cap keeps the words of at least M of
// its views), minfF (... of at least a share F of its views, rounded up), and the others of
// --help. Options that lost are gone (docs/results.md, "What we tried"; the history keeps them).

std::string Fixed(double v, int digits = 3);

struct Variant {
  std::string name = "paper";
  int min_views = 1;
  double min_view_fraction = 0;
  bool idf = false;  // idf: words weighted log(N / n) over the database caps (weighted_distance.h)
  // verifyK (scan mode): the top K re-ranked by the scan's fit (align/verify.h); vbagW, vturnsN,
  // vfitN, vviewsN, vrefineN, vvisP, vrevW set its other options.
  capgrasp::align::VerifyOptions verify;
  bool verify_on = false;
  double hub_weight = 0;  // vhubL, vhubzL (HubCorrect)
  capgrasp::align::HubForm hub_form = capgrasp::align::HubForm::kMean;
  bool PaperDistance() const { return !idf; }
  // For record notes: the distance when it is not the paper's Jaccard.
  std::string DistanceNote() const { return idf ? "; distance: idf-weighted Jaccard" : ""; }
  // The distance options for a database of caps (idf needs them).
  capgrasp::CapDistanceOptions Distance(const std::vector<capgrasp::CapSet>& sets) const {
    capgrasp::CapDistanceOptions o;
    if (idf) {
      std::vector<capgrasp::Bag> all;
      for (const auto& s : sets) all.insert(all.end(), s.caps.begin(), s.caps.end());
      o.weights = capgrasp::IdfWeights(all);
    }
    return o;
  }
  // Views a word must be seen in, for a cap of `members` views.
  int MinViews(std::size_t members) const {
    const int by_fraction =
        static_cast<int>(std::ceil(min_view_fraction * static_cast<double>(members) - 1e-9));
    return std::max({1, min_views, by_fraction});
  }
};

Variant ParseVariant(const std::string& text) {
  Variant v;
  v.name = text;
  auto number = [&](const std::string& tok, std::size_t prefix) {
    const std::string rest = tok.substr(prefix);
    char* end = nullptr;
    const double x = std::strtod(rest.c_str(), &end);
    if (rest.empty() || *end != '\0') throw UsageError{"--variants: bad number in '" + tok + "'"};
    return x;
  };
  bool tuned = false;  // a verify option given
  for (const std::string& tok : capgrasp::SplitString(text, '+')) {
    if (tok == "paper") continue;
    if (tok.rfind("minv", 0) == 0) {
      v.min_views = static_cast<int>(number(tok, 4));
      if (v.min_views < 1 || v.min_views > capgrasp::kNumViews)
        throw UsageError{"--variants: " + tok + ": M in [1, 60]"};
    } else if (tok.rfind("minf", 0) == 0) {
      v.min_view_fraction = number(tok, 4);
      if (!(v.min_view_fraction > 0 && v.min_view_fraction <= 1))
        throw UsageError{"--variants: " + tok + ": F in (0, 1]"};
    } else if (tok.rfind("verify", 0) == 0) {
      const double k = number(tok, 6);
      v.verify.top_k = static_cast<int>(k);
      v.verify_on = true;
      if (k != v.verify.top_k || v.verify.top_k < 1 || v.verify.top_k > 200)
        throw UsageError{"--variants: " + tok + ": K in [1, 200], whole"};
    } else if (tok.rfind("vbag", 0) == 0) {
      tuned = true;
      v.verify.bag_weight = number(tok, 4);
      if (!(v.verify.bag_weight >= 0 && v.verify.bag_weight <= 10))
        throw UsageError{"--variants: " + tok + ": W in [0, 10]"};
    } else if (tok.rfind("vturns", 0) == 0) {
      tuned = true;
      v.verify.symmetry_turns = static_cast<int>(number(tok, 6));
    } else if (tok.rfind("vfit", 0) == 0) {
      tuned = true;
      v.verify.fit_points = static_cast<std::size_t>(std::max(0.0, number(tok, 4)));
    } else if (tok.rfind("vviews", 0) == 0) {
      tuned = true;
      v.verify.candidate_views = static_cast<int>(number(tok, 6));
    } else if (tok.rfind("vvis", 0) == 0) {
      tuned = true;
      v.verify.visibility_pixels = static_cast<int>(number(tok, 4));
    } else if (tok.rfind("vcap", 0) == 0) {
      tuned = true;
      v.verify.inlier_radius_fraction = number(tok, 4);
    } else if (tok.rfind("vrev", 0) == 0) {
      tuned = true;
      v.verify.reverse_weight = number(tok, 4);
    } else if (tok.rfind("vhub", 0) == 0) {
      tuned = true;
      const bool z = tok.rfind("vhubz", 0) == 0;
      v.hub_form = z ? capgrasp::align::HubForm::kZScore : capgrasp::align::HubForm::kMean;
      v.hub_weight = number(tok, z ? 5 : 4);
      if (!(v.hub_weight >= 0 && v.hub_weight <= 10))
        throw UsageError{"--variants: " + tok + ": L in [0, 10]"};
    } else if (tok.rfind("vrefine", 0) == 0) {
      tuned = true;
      v.verify.refine_iterations = static_cast<int>(number(tok, 7));
    } else if (tok == "idf") {
      v.idf = true;
    } else {
      throw UsageError{"--variants: unknown token '" + tok +
                       "' (paper, minvM, minfF, idf, verifyK, vbagW, vturnsN, vfitN, vviewsN, "
                       "vrefineN, vvisP, vrevW, vcapF, vhubL, vhubzL)"};
    }
  }
  if (tuned && !v.verify_on)
    throw UsageError{"--variants: " + text + ": vbagW, vturnsN, ... need verifyK"};
  try {
    v.verify.Validate();
  } catch (const capgrasp::Error& e) {
    throw UsageError{"--variants: " + text + ": " + e.what()};
  }
  return v;
}

nlohmann::json ScoresJson(const capgrasp::eval::Scores& s) {
  return {{"nn", s.nn},
          {"first_tier", s.first_tier},
          {"second_tier", s.second_tier},
          {"e_measure", s.e_measure},
          {"dcg", s.dcg},
          {"precision_at_recall",
           std::vector<double>(s.precision_at_recall.begin(), s.precision_at_recall.end())}};
}

// ---------------------------------------------------------------------------------------------
// CapSets.

std::vector<std::vector<capgrasp::Bag>> LoadItemBags(const capgrasp::store::GraspDatabase& db,
                                                     const std::vector<Item>& items) {
  const char* hint = "run capgrasp-build --stages features,codebook,bags first";
  if (std::none_of(db.models().begin(), db.models().end(), [&](const auto& m) {
        return !db.bags(m.model_id).empty();
      })) {
    throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                          "the release has no view bags: " + std::string(hint));
  }
  std::vector<std::vector<capgrasp::Bag>> out;
  std::vector<std::string> lacking;
  for (const Item& item : items) {
    const std::vector<capgrasp::Bag>& bags = db.bags(item.model_id);
    if (bags.size() != static_cast<std::size_t>(capgrasp::kNumViews)) {
      lacking.push_back(item.model_name);
      out.emplace_back(capgrasp::kNumViews);
    } else {
      out.push_back(bags);
    }
  }
  if (!lacking.empty()) {
    std::string list;
    for (std::size_t i = 0; i < lacking.size() && i < 5; ++i) list += (i ? ", " : "") + lacking[i];
    if (lacking.size() > 5) list += ", ...";
    throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                          std::to_string(lacking.size()) + " of " + std::to_string(items.size()) +
                              " models lack the bags of their 60 views (" + list + "): " + hint);
  }
  return out;
}

std::vector<capgrasp::CapSet> MakeCapSets(const std::vector<std::vector<capgrasp::Bag>>& bags,
                                          SolidAngle omega,
                                          int jobs,
                                          int min_views = 1) {
  std::vector<capgrasp::CapSet> sets(bags.size());
  capgrasp::ParallelFor(bags.size(), jobs, [&](std::size_t i) {
    sets[i] = capgrasp::MakeCapSet(bags[i], capgrasp::Steradians(omega), min_views);
  });
  return sets;
}

capgrasp::CapIndex MakeIndex(const std::vector<capgrasp::CapSet>& sets) {
  capgrasp::CapIndex index(sets.front().caps.front().num_bits());
  for (const auto& s : sets) index.Add(s);
  return index;
}

// The weighted index of a variant with a distance of its own (idf) over the caps it
// searches; none for the paper's Jaccard.
std::optional<capgrasp::WeightedCapIndex> WeightedFor(const Variant& v,
                                                      const std::vector<capgrasp::CapSet>& sets) {
  if (v.PaperDistance()) return std::nullopt;
  std::optional<capgrasp::WeightedCapIndex> index(std::in_place, v.Distance(sets));
  for (const auto& s : sets) index->Add(s);
  return index;
}

// Every model's distance to `query` (a cap: eq. 1; a CapSet: eq. 2), in model order: by the
// popcount index, or by the weighted distance of a variant (idf) when it has one.
template <class Query>
std::vector<double> Distances(const capgrasp::CapIndex& index,
                              const std::optional<capgrasp::WeightedCapIndex>& weighted,
                              const Query& query) {
  if (weighted) return weighted->DistancesTo(query);
  std::vector<double> d;
  for (const auto& m : index.MatchAll(query)) d.push_back(m.distance);  // model order
  return d;
}

void RankAll(const capgrasp::CapIndex& index,
             const std::optional<capgrasp::WeightedCapIndex>& weighted,
             const capgrasp::Bag& cap,
             capgrasp::eval::QueryRanking* ranking) {
  const std::vector<double> d = Distances(index, weighted, cap);
  for (std::size_t m = 0; m < d.size(); ++m)
    ranking->results.push_back({static_cast<int>(m), d[m]});
}

RetrievalResult CapSetRetrieval(const capgrasp::eval::Labels& labels,
                                const std::vector<std::vector<capgrasp::Bag>>& bags,
                                SolidAngle omega,
                                const capgrasp::eval::RetrievalOptions& options,
                                int jobs,
                                bool quiet,
                                int min_views = 1,
                                double* words_per_cap = nullptr,
                                const Variant& variant = {},
                                std::vector<double>* distances = nullptr) {
  const std::vector<capgrasp::CapSet> sets = MakeCapSets(bags, omega, jobs, min_views);
  const capgrasp::CapIndex index = MakeIndex(sets);
  const std::optional<capgrasp::WeightedCapIndex> weighted = WeightedFor(variant, sets);
  if (words_per_cap) {
    double total = 0, caps = 0;
    for (const auto& set : sets)
      for (const auto& cap : set.caps) total += cap.Count(), caps += 1;
    *words_per_cap = total / caps;
  }
  const std::size_t n = sets.size();
  std::vector<double> matrix(n * n);
  capgrasp::Progress progress("capset " + std::string(capgrasp::SolidAngleName(omega)), n, quiet);
  capgrasp::ParallelFor(n, jobs, [&](std::size_t q) {
    const std::vector<double> d = Distances(index, weighted, sets[q]);
    std::copy(d.begin(), d.end(), matrix.begin() + static_cast<std::ptrdiff_t>(q * n));
    progress.Advance();
  });
  progress.Finish();
  if (distances) *distances = matrix;
  return capgrasp::eval::EvaluateMatrix(labels, matrix, options);
}

// Rankings as a row-major queries x items matrix (every ranking holds every item).
std::vector<double> RankingMatrix(const std::vector<capgrasp::eval::QueryRanking>& rankings,
                                  std::size_t n) {
  std::vector<double> d(rankings.size() * n, 1.0);
  for (std::size_t q = 0; q < rankings.size(); ++q)
    for (const auto& r : rankings[q].results)
      d[q * n + static_cast<std::size_t>(r.item)] = r.distance;
  return d;
}

// ---------------------------------------------------------------------------------------------
// Scan mode.

// Query-cap options matching the release (its parameters), the framing overridden by --framing.
capgrasp::QueryCapOptions QueryOptionsFromRelease(const capgrasp::store::GraspDatabase& db,
                                                  const std::optional<std::string>& framing_flag,
                                                  std::string* note) {
  capgrasp::QueryCapOptions o = db.query_options();
  if (framing_flag) o.framing = capgrasp::ParseFraming(*framing_flag);
  *note = "query options: framing " + std::string(capgrasp::FramingName(o.framing));
  o.Validate();
  return o;
}

// The stored view directions of every item (a rotated release's lattices are turned per
// model).
std::vector<std::array<Eigen::Vector3d, capgrasp::kNumViews>> LatticeDirections(
    const capgrasp::store::GraspDatabase& db, const std::vector<Item>& items) {
  std::vector<std::array<Eigen::Vector3d, capgrasp::kNumViews>> out(items.size());
  for (std::size_t i = 0; i < items.size(); ++i) {
    int have = 0;
    for (const auto& v : db.views(items[i].model_id)) {
      if (v.view_index < 0 || v.view_index >= capgrasp::kNumViews) continue;
      out[i][v.view_index] = v.direction.normalized();
      ++have;
    }
    if (have != capgrasp::kNumViews)
      throw capgrasp::Error(
          capgrasp::ErrorKind::kInvalidInput,
          "model '" + items[i].model_name + "' has " + std::to_string(have) +
              " stored view directions, not 60: the lattice diagnostics need its views");
  }
  return out;
}

// The lattice view of `lattice` nearest `direction` (ties: lower index).
int NearestLatticeView(const std::array<Eigen::Vector3d, capgrasp::kNumViews>& lattice,
                       const Eigen::Vector3d& direction) {
  const Eigen::Vector3d d = direction.normalized();
  int best = 0;
  for (int v = 1; v < capgrasp::kNumViews; ++v)
    if (lattice[v].dot(d) > lattice[best].dot(d) + 1e-12) best = v;
  return best;
}

// Per query (model i, centre k: index i * centres + k), the lattice view of the model nearest
// that scan centre direction; computed once, the queries of every variant and Omega use it.
std::vector<int> CentreLatticeViews(
    const std::vector<capgrasp::Mesh>& meshes,
    const std::vector<std::array<Eigen::Vector3d, capgrasp::kNumViews>>& lattices,
    int centres) {
  std::vector<int> views;
  for (std::size_t i = 0; i < meshes.size(); ++i) {
    const capgrasp::MeshStats stats = capgrasp::ComputeMeshStats(meshes[i]);
    for (int k = 0; k < centres; ++k)
      views.push_back(NearestLatticeView(lattices[i], capgrasp::BoxFaceDirection(stats, k)));
  }
  return views;
}

// Cameras AT the model's own lattice: the stored directions of the cap members of the lattice
// view `v` (the centre first); a diagnostic layout (the database cap's exact views).
std::vector<Eigen::Vector3d> LatticeCameraDirections(
    const std::array<Eigen::Vector3d, capgrasp::kNumViews>& lattice, int v, SolidAngle omega) {
  std::vector<Eigen::Vector3d> dirs = {lattice[v]};
  for (int m : capgrasp::CapMembers(v, omega))
    if (m != v) dirs.push_back(lattice[m]);
  return dirs;
}

// Where the scan's cameras stand and what they are (the scan ladder of issue 3: --scan-cameras,
// --scan-camera).
enum class CameraLayout {
  kRing,     // the benchmark: centre + 3-4 on the cap boundary (query/scan_cameras.h)
  kCap,      // the database cap's layout turned onto the centre direction
  kLattice,  // the cap members of the model's own lattice view nearest the centre (diagnostic)
};
enum class CameraKind {
  kSensor,        // the benchmark: 640 x 480, f = 525 px, 0.5-1.0 m, noise per --scan-noise
  kDatabase,      // the builder's camera (its resolution, 3 bounding radii, the true sphere's
                  // field of view), depth in millimetres through BuildQueryCap (diagnostic)
  kBuilderViews,  // the builder's own view function (RenderModelView + its 8-bit framing),
                  // SIFT and quantisation, no BuildQueryCap: reproduces the stored bags
};

struct ScanSetup {
  int centres = 6;
  // On psb-subset at pi the ring scored NN 0.574 and the 12-camera cap layout 0.432.
  CameraLayout layout = CameraLayout::kRing;
  CameraKind camera = CameraKind::kSensor;
  // Sensor noise on (the benchmark) or off (a diagnostic: what the noise costs), and its model.
  bool noise = true;
  capgrasp::SensorModel noise_model = capgrasp::SensorModel::kStructuredLight;
  // --scan-pose random: each object turned by a random rotation (seeded by model) before it is
  // scanned, its scan centres random directions (seeded by model and centre): poses off the
  // database's lattice and its bounding-box faces.
  bool random_pose = false;
  bool quiet = false;
  int jobs = 0;
  // The release's view resolution and framing (for kDatabase / kBuilderViews).
  int view_resolution = 256;
  double distance_factor = 3.0;
  // > 0: every model scaled to this bounding radius before it is scanned (a diagnostic: at
  // 1 m the millimetre depth steps are negligible against the 8-bit levels of 2R / 254).
  double radius_m = 0;
  // Non-empty: the canonical views of the first kPictureModels models' first centre direction
  // are written there as PNG, one file per view (for looking at them).
  fs::path pictures_dir;
};

constexpr std::size_t kPictureModels = 4;

std::string LayoutName(CameraLayout l) {
  return l == CameraLayout::kRing ? "ring" : l == CameraLayout::kCap ? "cap" : "lattice";
}
std::string CameraName(CameraKind c) {
  return c == CameraKind::kSensor     ? "sensor"
         : c == CameraKind::kDatabase ? "database"
                                      : "builder-views";
}

// Query caps of every item at one Omega: items x centres, in that order (every variant searches
// with them). `lattices`: the items' stored view directions (the kLattice layout).
std::vector<capgrasp::QueryCap> ScanQueries(
    const std::vector<capgrasp::Mesh>& meshes,
    const std::vector<std::array<Eigen::Vector3d, capgrasp::kNumViews>>& lattices,
    const capgrasp::Quantiser& quantiser,
    SolidAngle omega,
    const ScanSetup& setup,
    const capgrasp::QueryCapOptions& query_options,
    std::atomic<int>* omega_mismatches,
    const capgrasp::align::VerifyOptions* verify = nullptr,
    std::vector<std::optional<capgrasp::align::VerifySource>>* sources = nullptr) {
  const std::size_t n = meshes.size();
  const int c = setup.centres;
  std::vector<capgrasp::QueryCap> caps(n * c);
  if (sources) sources->assign(n * c, std::nullopt);
  capgrasp::EmbreeDevice device("threads=1");
  capgrasp::Progress progress(
      "scan " + std::string(capgrasp::SolidAngleName(omega)), n, setup.quiet);
  capgrasp::ParallelFor(n, setup.jobs, [&](std::size_t i) {
    capgrasp::Mesh mesh = meshes[i];
    capgrasp::MeshStats stats = capgrasp::ComputeMeshStats(mesh);
    // Unitless collections: bring objects to a graspable size (bounding radius 0.15 m). The
    // database-camera diagnostics keep the release's mesh as the builder rendered it.
    if (setup.radius_m > 0) {
      mesh.Scale(setup.radius_m / stats.sphere_radius_m);
      stats = capgrasp::ComputeMeshStats(mesh);
    } else if (setup.camera == CameraKind::kSensor &&
               capgrasp::SensorScanRadiusM(stats.sphere_radius_m) != stats.sphere_radius_m) {
      mesh.Scale(capgrasp::SensorScanRadiusM(stats.sphere_radius_m) / stats.sphere_radius_m);
      stats = capgrasp::ComputeMeshStats(mesh);
    }
    std::mt19937_64 pose_rng(capgrasp::MixSeed(0x5ca9 + i));
    auto gaussian = [&] { return std::normal_distribution<double>(0, 1)(pose_rng); };
    if (setup.random_pose) {
      const Eigen::Quaterniond turn =
          Eigen::Quaterniond(gaussian(), gaussian(), gaussian(), gaussian()).normalized();
      mesh.Transform(Eigen::Affine3d(turn.toRotationMatrix()));
      stats = capgrasp::ComputeMeshStats(mesh);
    }
    const capgrasp::EmbreeScene scene(device, mesh);
    const Eigen::Vector3d target = stats.sphere_center;
    capgrasp::ModelViewOptions view_options;
    view_options.resolution = setup.view_resolution;
    view_options.distance_factor = setup.distance_factor;
    view_options.jobs = 1;
    for (int k = 0; k < c; ++k) {
      Eigen::Vector3d centre = capgrasp::BoxFaceDirection(stats, k);
      if (setup.random_pose)
        centre = Eigen::Vector3d(gaussian(), gaussian(), gaussian()).normalized();
      std::vector<Eigen::Vector3d> dirs;
      switch (setup.layout) {
        case CameraLayout::kRing:
          dirs = capgrasp::RingCameraDirections(centre, omega);
          break;
        case CameraLayout::kCap:
          dirs = capgrasp::CapLayoutDirections(centre, omega);
          break;
        case CameraLayout::kLattice:
          dirs =
              LatticeCameraDirections(lattices[i], NearestLatticeView(lattices[i], centre), omega);
          break;
      }
      if (setup.camera == CameraKind::kBuilderViews) {
        // The builder's path exactly (build/builder.cc Render + features + bags).
        capgrasp::QueryCap q;
        q.cap = capgrasp::Bag(quantiser.size());
        q.omega = omega;
        for (const auto& d : dirs) {
          const capgrasp::ModelView v = capgrasp::RenderModelView(
              scene, stats.sphere_center, stats.sphere_radius_m, d, view_options);
          const cv::Mat image8 = query_options.framing == capgrasp::Framing::kSphere
                                     ? v.image8
                                     : capgrasp::MakeSilhouetteView(
                                           v.depth, v.frame.intrinsics, query_options.canonical)
                                           .image8;
          q.frame_bags.push_back(
              capgrasp::CanonicalViewBag(image8, quantiser, query_options.sift, &q.features));
          q.cap |= q.frame_bags.back();
        }
        caps[i * c + k] = std::move(q);
        continue;
      }
      capgrasp::SensorNoise noise;
      noise.enabled = setup.noise;
      noise.model = setup.noise_model;
      const std::uint64_t seed = (static_cast<std::uint64_t>(i) << 20) ^ (k << 8);
      std::vector<capgrasp::DepthFrame> frames;
      if (setup.camera == CameraKind::kDatabase) {
        for (std::size_t f = 0; f < dirs.size(); ++f) {
          noise.seed = capgrasp::MixSeed(seed ^ f);
          const capgrasp::ViewFrame vf = capgrasp::FrameModelView(
              stats.sphere_center, stats.sphere_radius_m, dirs[f], view_options);
          frames.push_back(
              {capgrasp::RenderSensorView(scene, vf.intrinsics, vf.camera_to_world, noise, 1),
               vf.intrinsics,
               vf.camera_to_world});
        }
      } else {
        frames =
            capgrasp::SimulateSensorScan(scene, target, stats.sphere_radius_m, dirs, seed, noise);
      }
      const bool pictures = !setup.pictures_dir.empty() && i < kPictureModels && k == 0;
      capgrasp::QueryCap q;
      try {
        const capgrasp::ScanFrames scan = capgrasp::PrepareScanFrames(frames);
        capgrasp::QueryCapOptions options = query_options;
        options.keep_debug = pictures;  // the views only where they are written
        q = capgrasp::BuildQueryCap(scan, quantiser, options);
        // The verifying variants' scan (the query cap picks the rough stage's views). Too few
        // points to fit: the query keeps its bag order.
        if (sources) try {
            (*sources)[i * c + k] =
                capgrasp::align::MakeVerifySource(capgrasp::align::ScanSource(scan, q), *verify);
          } catch (const capgrasp::Error& e) {
            if (e.kind() != capgrasp::ErrorKind::kInvalidInput) throw;
          }
      } catch (const capgrasp::Error& e) {
        // A view that sees nothing (a flat model edge-on) is a failed query, not a failed
        // run: its empty cap ranks every model at distance 1.
        if (e.kind() != capgrasp::ErrorKind::kInvalidInput) throw;
        q.cap = capgrasp::Bag(quantiser.size());
        q.frame_bags.assign(1, q.cap);
        q.omega = omega;
      }
      if (q.omega != omega) ++*omega_mismatches;
      if (pictures) {
        for (std::size_t j = 0; j < q.canonical_views.size(); ++j) {
          std::string omega_name(capgrasp::SolidAngleName(omega));
          std::replace(omega_name.begin(), omega_name.end(), '/', '_');
          std::ostringstream name;  // (GCC 12 warns falsely on "m" + std::to_string(i))
          name << 'm' << i << '_' << omega_name << "_v" << j << ".png";
          const fs::path file = setup.pictures_dir / name.str();
          if (!cv::imwrite(file.string(), q.canonical_views[j]))
            throw capgrasp::Error(capgrasp::ErrorKind::kIo,
                                  file.string() + ": cannot write the picture");
        }
      }
      q.canonical_views.clear();
      caps[i * c + k] = std::move(q);
    }
    progress.Advance();
  });
  progress.Finish();
  return caps;
}

// verifyK: each scan query's top K by the bag (its own model left out when it is), re-ranked
// by the scan's fit (align/verify.h) ahead of the rest; a query without a source (too few
// points) keeps its order. Returns each verified query's re-rank CPU time (ms, one thread).
std::vector<double> VerifyRankings(
    const std::vector<capgrasp::align::AlignModel>& models,
    const std::vector<std::optional<capgrasp::align::VerifySource>>& sources,
    const capgrasp::align::VerifyOptions& options,
    double hub_weight,
    capgrasp::align::HubForm hub_form,
    const std::vector<capgrasp::align::FitPriors>* stored_priors,
    const std::vector<SolidAngle>& query_omegas,
    bool leave_own_out,
    int jobs,
    std::vector<capgrasp::eval::QueryRanking>* rankings) {
  std::vector<double> ms(rankings->size(), -1);
  std::vector<std::vector<capgrasp::align::VerifiedMatch>> verified_all(rankings->size());
  capgrasp::ParallelFor(rankings->size(), jobs, [&](std::size_t q) {
    if (!sources[q]) return;
    capgrasp::eval::QueryRanking& r = (*rankings)[q];
    std::vector<capgrasp::CapMatch> order;
    for (const auto& res : r.results)
      if (!(leave_own_out && res.item == r.query_item))
        order.push_back({.model = res.item, .distance = res.distance});
    std::stable_sort(order.begin(), order.end(), [](const auto& a, const auto& b) {
      return a.distance != b.distance ? a.distance < b.distance : a.model < b.model;
    });
    order.resize(std::min(order.size(), static_cast<std::size_t>(options.top_k)));
    std::vector<const capgrasp::align::AlignModel*> prepared;
    for (const auto& m : order) prepared.push_back(&models[static_cast<std::size_t>(m.model)]);
    timespec t0{}, t1{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t0);
    verified_all[q] = capgrasp::align::Rerank(*sources[q], order, prepared, options);
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t1);
    ms[q] = (t1.tv_sec - t0.tv_sec) * 1e3 + (t1.tv_nsec - t0.tv_nsec) * 1e-6;
  });
  if (hub_weight > 0 && stored_priors) {
    // vhubL with the release's priors (its priors stage), at each scan's estimated Omega, as
    // the query server applies them; a query at an Omega without priors stays uncorrected.
    for (std::size_t q = 0; q < rankings->size(); ++q) {
      const auto& priors = (*stored_priors)[static_cast<std::size_t>(query_omegas[q])];
      if (!priors.empty())
        capgrasp::align::HubCorrect(
            verified_all[q], priors, (*rankings)[q].query_item, hub_weight, hub_form);
    }
  } else if (hub_weight > 0) {
    // --hub-priors scans: the priors from the other models' queries of this run.
    capgrasp::align::FitPriors priors;
    for (std::size_t q = 0; q < rankings->size(); ++q)
      priors.Add((*rankings)[q].query_item, verified_all[q]);
    for (std::size_t q = 0; q < rankings->size(); ++q)
      capgrasp::align::HubCorrect(
          verified_all[q], priors, (*rankings)[q].query_item, hub_weight, hub_form);
  }
  for (std::size_t q = 0; q < rankings->size(); ++q) {
    if (!sources[q]) continue;
    // The verified K ahead of every other model (distances below the bag's [0, 1]), by score.
    std::map<int, double> placed;
    const auto& verified = verified_all[q];
    for (std::size_t i = 0; i < verified.size(); ++i)
      placed[verified[i].match.model] = -2.0 + 1e-3 * static_cast<double>(i);
    for (auto& res : (*rankings)[q].results)
      if (auto it = placed.find(res.item); it != placed.end()) res.distance = it->second;
  }
  std::vector<double> out;
  for (double t : ms)
    if (t >= 0) out.push_back(t);
  return out;
}

std::string VerifyNote(std::vector<double> ms, const capgrasp::align::VerifyOptions& o) {
  if (ms.empty()) return "; no query verified (none had enough scan points)";
  std::sort(ms.begin(), ms.end());
  return "; verified " + std::to_string(ms.size()) + " queries: top " + std::to_string(o.top_k) +
         ", bag weight " + Fixed(o.bag_weight, 2) + ", " + std::to_string(o.fit_points) +
         " fit points, " + std::to_string(o.symmetry_turns) + " turns, " +
         std::to_string(o.candidate_views) + " views, " + std::to_string(o.refine_iterations) +
         " refine iterations, visibility " + std::to_string(o.visibility_pixels) +
         " px, weights forward / reverse " + Fixed(o.forward_weight, 2) + " / " +
         Fixed(o.reverse_weight, 2) + "; re-rank CPU per query median " +
         Fixed(ms[ms.size() / 2], 1) + " ms, 90th percentile " + Fixed(ms[ms.size() * 9 / 10], 1) +
         " ms";
}

// ---------------------------------------------------------------------------------------------
// Baselines.

template <typename Descriptor, typename Distance>
RetrievalResult DescriptorRetrieval(const capgrasp::eval::Labels& labels,
                                    const std::vector<capgrasp::Mesh>& meshes,
                                    const std::string& name,
                                    Descriptor descriptor,
                                    Distance distance,
                                    const capgrasp::eval::RetrievalOptions& options,
                                    int jobs,
                                    bool quiet,
                                    std::vector<double>* distances) {
  const std::size_t n = meshes.size();
  std::vector<std::vector<double>> d(n);
  {
    capgrasp::Progress progress(name, n, quiet);
    capgrasp::ParallelFor(n, jobs, [&](std::size_t i) {
      d[i] = descriptor(meshes[i]);
      progress.Advance();
    });
  }
  std::vector<double> matrix(n * n);
  capgrasp::ParallelFor(n, jobs, [&](std::size_t i) {
    for (std::size_t j = 0; j < n; ++j) matrix[i * n + j] = distance(d[i], d[j]);
  });
  *distances = matrix;
  return capgrasp::eval::EvaluateMatrix(labels, matrix, options);
}

// ---------------------------------------------------------------------------------------------

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s << std::fixed << std::setprecision(digits) << v;
  return s.str();
}

std::string CurveLabel(const Record& r) {
  if (r.method == "zernike") return "3D Zernike (full model)";
  if (r.method == "d2") return "D2 shape distribution (full model)";
  std::string omega = r.omega == "0" ? "0" : r.omega;
  return std::string(r.mode == "scan" ? "scan cap" : "CapSet") + ", Omega = " + omega +
         (r.variant == "paper" ? "" : ", " + r.variant);
}

int RunRetrieval(const std::vector<std::string>& argv) {
  const Args args = capgrasp::ParseCliArgs(argv,
                                           {"--db",
                                            "--classes",
                                            "--mode",
                                            "--json",
                                            "--plot",
                                            "--omega",
                                            "--baselines",
                                            "--jobs",
                                            "--scan-centres",
                                            "--scan-cameras",
                                            "--framing",
                                            "--variants",
                                            "--scan-noise",
                                            "--query",
                                            "--scan-camera",
                                            "--scan-radius-m",
                                            "--scan-pictures",
                                            "--distances",
                                            "--scan-pose",
                                            "--hub-priors"},
                                           {"--keep-own-model", "--quiet"});
  const fs::path db_path = args.Required("--db");
  const fs::path cla_path = args.Required("--classes");
  const std::string mode = args.Required("--mode");
  if (mode != "capset" && mode != "scan" && mode != "baselines")
    throw UsageError{"--mode: '" + mode + "' is not capset, scan or baselines"};
  const fs::path json_path = args.Required("--json");
  const fs::path plot_path = args.Required("--plot");
  std::vector<SolidAngle> omegas(capgrasp::kStandardSolidAngles.begin(),
                                 capgrasp::kStandardSolidAngles.end());
  if (auto list = args.Get("--omega")) {
    omegas.clear();
    for (const std::string& item : capgrasp::SplitString(*list, ',')) {
      const SolidAngle o = capgrasp::ParseSolidAngle(item);
      if (std::find(omegas.begin(), omegas.end(), o) == omegas.end()) omegas.push_back(o);
    }
    if (omegas.empty()) throw UsageError{"--omega: empty list"};
  }
  bool zernike = true, d2 = true;
  if (auto list = args.Get("--baselines")) {
    zernike = d2 = false;
    for (const std::string& item : capgrasp::SplitString(*list, ',')) {
      if (item == "zernike")
        zernike = true;
      else if (item == "d2")
        d2 = true;
      else if (item != "none")
        throw UsageError{"--baselines: unknown baseline '" + item + "' (zernike, d2, none)"};
    }
  }
  if (mode == "baselines" && !zernike && !d2)
    throw UsageError{"--mode baselines with --baselines none: nothing to do"};
  const int jobs = args.Has("--jobs") ? IntArg(args.Required("--jobs"), "--jobs", 0, 4096) : 0;
  const bool quiet = args.Has("--quiet");
  const bool keep = args.Has("--keep-own-model");
  ScanSetup scan;
  scan.jobs = jobs;
  scan.quiet = quiet;
  if (auto c = args.Get("--scan-centres")) scan.centres = IntArg(*c, "--scan-centres", 1, 6);
  if (auto c = args.Get("--scan-cameras")) {
    if (*c == "ring")
      scan.layout = CameraLayout::kRing;
    else if (*c == "cap")
      scan.layout = CameraLayout::kCap;
    else if (*c == "lattice")
      scan.layout = CameraLayout::kLattice;
    else
      throw UsageError{"--scan-cameras: expected ring, cap or lattice, got '" + *c + "'"};
  }
  if (auto c = args.Get("--scan-camera")) {
    if (*c == "sensor")
      scan.camera = CameraKind::kSensor;
    else if (*c == "database")
      scan.camera = CameraKind::kDatabase;
    else if (*c == "builder-views")
      scan.camera = CameraKind::kBuilderViews;
    else
      throw UsageError{"--scan-camera: expected sensor, database or builder-views, got '" + *c +
                       "'"};
  }
  if (auto r = args.Get("--scan-radius-m")) {
    char* end = nullptr;
    scan.radius_m = std::strtod(r->c_str(), &end);
    if (r->empty() || *end != '\0' || !(scan.radius_m >= 0.01 && scan.radius_m <= 10))
      throw UsageError{"--scan-radius-m: expected metres in [0.01, 10], got '" + *r + "'"};
  }
  const std::string query_kind = args.Get("--query").value_or("capset");
  if (query_kind != "capset" && query_kind != "single-cap")
    throw UsageError{"--query: expected capset or single-cap, got '" + query_kind + "'"};
  if (args.Has("--query") && mode != "capset") throw UsageError{"--query is for --mode capset"};
  if (auto d = args.Get("--scan-pictures")) {
    if (mode != "scan") throw UsageError{"--scan-pictures is for --mode scan"};
    // The builder's own view function writes no query views (the release holds them).
    if (scan.camera == CameraKind::kBuilderViews)
      throw UsageError{"--scan-pictures needs frames (not --scan-camera builder-views)"};
    scan.pictures_dir = *d;
    if (!fs::is_directory(scan.pictures_dir))
      throw capgrasp::Error(capgrasp::ErrorKind::kIo, "--scan-pictures: no such directory " + *d);
  }
  if (auto p = args.Get("--scan-pose")) {
    if (*p != "faces" && *p != "random")
      throw UsageError{"--scan-pose: expected faces or random, got '" + *p + "'"};
    scan.random_pose = *p == "random";
    if (scan.random_pose && (scan.layout == CameraLayout::kLattice || mode != "scan"))
      throw UsageError{"--scan-pose random is for --mode scan without --scan-cameras lattice"};
  }
  bool hub_priors_from_release = true;
  if (auto h = args.Get("--hub-priors")) {
    if (*h != "release" && *h != "scans")
      throw UsageError{"--hub-priors: expected release or scans, got '" + *h + "'"};
    hub_priors_from_release = *h == "release";
  }
  if (auto c = args.Get("--scan-noise")) {
    if (*c == "off") {
      scan.noise = false;
    } else if (*c != "on") {
      try {
        scan.noise_model = capgrasp::ParseSensorModel(*c, "--scan-noise");
      } catch (const capgrasp::Error& e) {
        throw UsageError{std::string(e.what()) + " (or on, off)"};
      }
    }
  }
  if (auto f = args.Get("--framing")) capgrasp::ParseFraming(*f);  // checked before any work
  // The paper's method always runs first; variants are measured beside it.
  std::vector<Variant> variants = {Variant{}};
  if (auto list = args.Get("--variants")) {
    for (const std::string& item : capgrasp::SplitString(*list, ',')) {
      Variant v = ParseVariant(item);
      if (item != "paper") variants.push_back(v);
    }
  }
  std::optional<fs::path> distances_prefix;
  if (auto d = args.Get("--distances")) distances_prefix = *d;
  // Output paths are checked before hours of work.
  for (const fs::path& p : {json_path, plot_path, distances_prefix.value_or(json_path)}) {
    const fs::path dir = p.has_parent_path() ? p.parent_path() : fs::path(".");
    if (!fs::is_directory(dir))
      throw capgrasp::Error(capgrasp::ErrorKind::kIo,
                            p.string() + ": directory " + dir.string() + " does not exist");
  }

  if (!fs::is_regular_file(db_path))
    throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                          "--db: no such release file " + db_path.string());
  if (!fs::is_regular_file(cla_path))
    throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                          "--classes: no such file " + cla_path.string());
  const capgrasp::store::GraspDatabase db = capgrasp::store::GraspDatabase::Load(
      db_path,
      {.meshes = mode == "scan" || zernike || d2 || query_kind == "single-cap",
       .grasps = false,
       .view_images = false});
  std::vector<std::string> missing;
  const std::vector<Item> items = MatchItems(db, cla_path, &missing);
  if (items.empty())
    throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                          "none of the models of " + cla_path.string() + " is in " +
                              db_path.string() + " (ids are matched to model names)");
  if (!missing.empty()) {
    std::cerr << "capgrasp-eval: note: " << missing.size()
              << " .cla ids are not in the release (first: '" << missing.front()
              << "'); evaluating the " << items.size() << " found\n";
  }
  std::vector<std::string> class_names;
  for (const Item& it : items) class_names.push_back(it.class_name);
  const capgrasp::eval::Labels labels = capgrasp::eval::MakeLabels(class_names);
  const capgrasp::eval::RetrievalOptions options{.leave_own_model_out = !keep};
  const std::string own = keep ? "kept" : "left_out";

  std::vector<Record> records;
  std::vector<std::string> notes;
  // The release's view bags of every item (the database side of every variant).
  std::vector<std::vector<capgrasp::Bag>> bags;
  if (mode != "baselines") bags = LoadItemBags(db, items);
  const capgrasp::Quantiser* quantiser = nullptr;
  if (mode == "scan") {
    if (!db.has_codebook())
      throw capgrasp::Error(
          capgrasp::ErrorKind::kInvalidInput,
          "the release has no codebook: run capgrasp-build --stages features,codebook,bags first");
    quantiser = &db.quantiser();
  }
  std::string query_note;
  const capgrasp::QueryCapOptions release_query =
      mode == "baselines" ? capgrasp::QueryCapOptions{}
                          : QueryOptionsFromRelease(db, args.Get("--framing"), &query_note);

  std::vector<capgrasp::Mesh> meshes;
  // Stored view directions: the single-cap query and the lattice camera layout stand on them.
  std::vector<std::array<Eigen::Vector3d, capgrasp::kNumViews>> lattices;
  if (query_kind == "single-cap" || (mode == "scan" && scan.layout == CameraLayout::kLattice))
    lattices = LatticeDirections(db, items);
  if (mode == "scan") {
    // The builder's view options (resolution, distance) for the database-camera diagnostics.
    scan.view_resolution = db.parameters().view_resolution;
    scan.distance_factor = db.parameters().distance_factor;
  }
  if (mode == "scan" || zernike || d2 || query_kind == "single-cap") {
    capgrasp::Progress progress("load meshes", items.size(), quiet);
    for (const Item& it : items) {
      meshes.push_back(db.mesh(it.model_id));
      progress.Advance();
    }
  }
  const std::vector<int> centre_views =
      lattices.empty() ? std::vector<int>{} : CentreLatticeViews(meshes, lattices, scan.centres);

  if (mode == "capset") {
    for (const Variant& v : variants) {
      for (SolidAngle omega : omegas) {
        const int min_views = v.MinViews(capgrasp::CapMembers(0, omega).size());
        double words = 0;
        const std::string note_words =
            " words per database cap (of " + std::to_string(bags.front().front().num_bits()) +
            "), words kept when in >= " + std::to_string(min_views) + " of the cap's views";
        if (query_kind == "single-cap") {
          // Step a1 of the scan ladder: ONE stored cap of the query's model (at the lattice
          // view nearest each scan centre direction) against every CapSet (eq. 1), no sensor.
          const std::vector<capgrasp::CapSet> sets = MakeCapSets(bags, omega, jobs, min_views);
          const capgrasp::CapIndex index = MakeIndex(sets);
          const std::optional<capgrasp::WeightedCapIndex> weighted = WeightedFor(v, sets);
          for (const auto& set : sets)
            for (const auto& cap : set.caps)
              words += cap.Count() / static_cast<double>(set.caps.size() * sets.size());
          const int c = scan.centres;
          std::vector<capgrasp::eval::QueryRanking> rankings(items.size() * c);
          capgrasp::ParallelFor(rankings.size(), jobs, [&](std::size_t q) {
            const std::size_t i = q / c;
            const capgrasp::Bag& cap = sets[i].caps[sets[i].caps.size() == 1 ? 0 : centre_views[q]];
            rankings[q].query_item = static_cast<int>(i);
            RankAll(index, weighted, cap, &rankings[q]);
          });
          records.push_back({"capset",
                             "capset",
                             std::string(capgrasp::SolidAngleName(omega)),
                             capgrasp::eval::EvaluateRankings(labels, rankings, options),
                             std::to_string(rankings.size()) +
                                 " queries: the model's stored cap at the lattice view "
                                 "nearest each of " +
                                 std::to_string(c) + " scan centre directions, eq. 1; " +
                                 Fixed(words, 1) + note_words + v.DistanceNote(),
                             v.name,
                             "single-cap",
                             RankingMatrix(rankings, items.size())});
          continue;
        }
        std::vector<double> matrix;
        RetrievalResult result = CapSetRetrieval(
            labels, bags, omega, options, jobs, quiet, min_views, &words, v, &matrix);
        records.push_back({"capset",
                           "capset",
                           std::string(capgrasp::SolidAngleName(omega)),
                           std::move(result),
                           Fixed(words, 1) + note_words + v.DistanceNote(),
                           v.name,
                           "capset",
                           std::move(matrix)});
      }
    }
  } else if (mode == "scan") {
    const std::string scan_query =
        "scan " + CameraName(scan.camera) + " " + LayoutName(scan.layout) +
        (scan.camera == CameraKind::kBuilderViews ? ""
         : scan.noise ? " noise " + std::string(capgrasp::SensorModelName(scan.noise_model))
                      : std::string(" noise off")) +
        (scan.radius_m > 0 ? " radius " + Fixed(scan.radius_m, 2) + " m" : "") +
        (scan.random_pose ? " random pose" : "");
    notes.push_back(query_note + (scan.noise ? "" : "; sensor noise OFF (diagnostic)") +
                    "; query: " + scan_query);
    // Geometric verification (verifyK): every item prepared for alignment once, as the server's
    // cache holds them; the scans thinned for the largest point counts asked.
    const bool verifying =
        std::any_of(variants.begin(), variants.end(), [](const Variant& v) { return v.verify_on; });
    std::vector<capgrasp::align::AlignModel> align_models;
    capgrasp::align::VerifyOptions thin;
    if (verifying) {
      for (const Variant& v : variants)
        if (v.verify_on) {
          thin.fit_points = std::max(thin.fit_points, v.verify.fit_points);
          thin.silhouette_points = std::max(thin.silhouette_points, v.verify.silhouette_points);
          thin.visibility_pixels = std::max(thin.visibility_pixels, v.verify.visibility_pixels);
        }
      const auto dirs = lattices.empty() ? LatticeDirections(db, items) : lattices;
      const capgrasp::EmbreeDevice device("threads=1");
      align_models.resize(items.size());
      capgrasp::Progress progress("prepare models", items.size(), quiet);
      capgrasp::ParallelFor(items.size(), jobs, [&](std::size_t i) {
        align_models[i] = capgrasp::align::PrepareModel(
            device,
            meshes[i],
            capgrasp::ComputeMeshStats(meshes[i]),
            std::vector<Eigen::Vector3d>(dirs[i].begin(), dirs[i].end()),
            bags[i]);
        progress.Advance();
      });
      progress.Finish();
    }
    // The release's fit priors (its priors stage) over item indices; scan models outside the
    // items (a class file naming a subset) keep ids of their own.
    std::vector<capgrasp::align::FitPriors> stored_priors(capgrasp::kStandardSolidAngles.size());
    const bool hub = std::any_of(
        variants.begin(), variants.end(), [](const Variant& v) { return v.hub_weight > 0; });
    if (hub && hub_priors_from_release) {
      if (db.fit_priors().empty())
        throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                              db_path.string() +
                                  ": the release stores no fit priors for the vhub variants "
                                  "(capgrasp-build --stages priors), or use --hub-priors scans");
      std::map<std::int64_t, int> item_of;
      for (std::size_t i = 0; i < items.size(); ++i)
        item_of[items[i].model_id] = static_cast<int>(i);
      auto id_of = [&](std::int64_t model_id) {
        const auto it = item_of.find(model_id);
        return it != item_of.end()
                   ? it->second
                   : static_cast<int>(items.size() + static_cast<std::size_t>(model_id));
      };
      for (const auto& r : db.fit_priors())
        stored_priors[static_cast<std::size_t>(r.omega)].AddSums(
            id_of(r.scan_model_id),
            id_of(r.model_id),
            {.sum = r.score_sum, .sum2 = r.score_sum2, .count = r.scans});
    }
    for (SolidAngle omega : omegas) {
      std::atomic<int> mismatches{0};
      std::vector<std::optional<capgrasp::align::VerifySource>> sources;
      const auto caps = ScanQueries(meshes,
                                    lattices,
                                    *quantiser,
                                    omega,
                                    scan,
                                    release_query,
                                    &mismatches,
                                    verifying ? &thin : nullptr,
                                    verifying ? &sources : nullptr);
      const std::string name(capgrasp::SolidAngleName(omega));
      for (std::size_t vi = 0; vi < variants.size(); ++vi) {
        const Variant& v = variants[vi];
        const std::vector<capgrasp::CapSet> db_sets =
            MakeCapSets(bags, omega, jobs, v.MinViews(capgrasp::CapMembers(0, omega).size()));
        const capgrasp::CapIndex index = MakeIndex(db_sets);
        const std::optional<capgrasp::WeightedCapIndex> weighted = WeightedFor(v, db_sets);
        std::vector<capgrasp::eval::QueryRanking> rankings(caps.size());
        std::atomic<long long> features{0}, empty{0}, words{0}, same_as_stored{0};
        std::vector<double> own_distance(caps.size(), 1.0);
        const int min_views = v.MinViews(capgrasp::CapMembers(0, omega).size());
        capgrasp::ParallelFor(caps.size(), jobs, [&](std::size_t q) {
          capgrasp::Bag cap =
              capgrasp::WordsInAtLeast(caps[q].frame_bags, v.MinViews(caps[q].frame_bags.size()));
          features += caps[q].features;
          words += cap.Count();
          if (cap.Empty()) ++empty;
          const std::size_t i = q / scan.centres;
          rankings[q].query_item = static_cast<int>(i);
          RankAll(index, weighted, cap, &rankings[q]);
          own_distance[q] = rankings[q].results[i].distance;
          // The query's model's stored cap at the lattice view nearest the scan's centre.
          if (!centre_views.empty() &&
              cap == capgrasp::MakeCap(
                         bags[i], centre_views[q], capgrasp::Steradians(omega), min_views))
            ++same_as_stored;
        });
        std::vector<double> verify_ms;
        std::vector<SolidAngle> query_omegas;
        for (const auto& cap : caps) query_omegas.push_back(cap.omega);
        if (v.verify_on)
          verify_ms = VerifyRankings(align_models,
                                     sources,
                                     v.verify,
                                     v.hub_weight,
                                     v.hub_form,
                                     hub_priors_from_release ? &stored_priors : nullptr,
                                     query_omegas,
                                     !keep,
                                     jobs,
                                     &rankings);
        double mean_own = 0;
        for (double d : own_distance) mean_own += d / static_cast<double>(own_distance.size());
        std::string rec_note =
            std::to_string(caps.size()) + " queries, " +
            Fixed(static_cast<double>(features) / caps.size(), 1) + " features and " +
            Fixed(static_cast<double>(words) / caps.size(), 1) + " words per query, " +
            std::to_string(empty.load()) + " empty caps, " + std::to_string(mismatches.load()) +
            " with an estimated Omega other than " + name +
            ", mean eq. 1 distance to the own model's CapSet " + Fixed(mean_own) +
            v.DistanceNote() +
            (lattices.empty()
                 ? ""
                 : ", " + std::to_string(same_as_stored.load()) +
                       " equal to the own model's stored cap at the nearest lattice view") +
            (verify_ms.empty() ? "" : VerifyNote(verify_ms, v.verify)) +
            (v.hub_weight > 0
                 ? "; hub correction " +
                       std::string(v.hub_form == capgrasp::align::HubForm::kZScore ? "z " : "") +
                       Fixed(v.hub_weight, 2) +
                       (hub_priors_from_release ? " (the release's priors)"
                                                : " (priors from this run's scans)")
                 : "");
        records.push_back({"capset",
                           "scan",
                           name,
                           capgrasp::eval::EvaluateRankings(labels, rankings, options),
                           rec_note,
                           v.name,
                           scan_query,
                           RankingMatrix(rankings, items.size())});
      }
    }
  }
  if (zernike) {
    std::vector<double> matrix;
    RetrievalResult result = DescriptorRetrieval(
        labels,
        meshes,
        "zernike",
        [](const capgrasp::Mesh& m) { return capgrasp::eval::ZernikeDescriptor(m); },
        capgrasp::eval::L2Distance,
        options,
        jobs,
        quiet,
        &matrix);
    records.push_back({"zernike",
                       "full_model",
                       "4pi",
                       std::move(result),
                       "order 20, 64^3 area-weighted surface shell, L2",
                       "paper",
                       "",
                       std::move(matrix)});
  }
  if (d2) {
    std::vector<double> matrix;
    RetrievalResult result = DescriptorRetrieval(
        labels,
        meshes,
        "d2",
        [](const capgrasp::Mesh& m) { return capgrasp::eval::D2Descriptor(m); },
        capgrasp::eval::L1Distance,
        options,
        jobs,
        quiet,
        &matrix);
    records.push_back({"d2",
                       "full_model",
                       "4pi",
                       std::move(result),
                       "2^18 pairs, 64 bins over 3 x mean distance, L1",
                       "paper",
                       "",
                       std::move(matrix)});
  }

  // PSB distance matrices (--distances): one N x N file per record, and per scan centre.
  std::map<const Record*, std::vector<std::string>> matrix_files;
  if (distances_prefix) {
    const std::size_t n = items.size();
    for (const Record& r : records) {
      if (r.distances.empty()) continue;
      const std::size_t rows = r.distances.size() / n;
      const std::size_t parts = rows / n;  // scan centres (1 for a full matrix)
      std::string omega = r.omega;
      std::replace(omega.begin(), omega.end(), '/', '_');
      const std::string kind = r.method != "capset" ? r.method
                               : r.mode == "scan"   ? "scan"
                                                    : r.query;
      for (std::size_t k = 0; k < parts; ++k) {
        std::vector<double> m(n * n);
        for (std::size_t i = 0; i < n; ++i)
          std::copy_n(r.distances.begin() + static_cast<std::ptrdiff_t>((i * parts + k) * n),
                      n,
                      m.begin() + static_cast<std::ptrdiff_t>(i * n));
        const std::string file = distances_prefix->string() + "." + kind + "." + omega + "." +
                                 r.variant + (parts > 1 ? ".c" + std::to_string(k) : "") +
                                 ".matrix";
        capgrasp::eval::WritePsbMatrix(file, m, n);
        matrix_files[&r].push_back(file);
      }
    }
  }

  // Table.
  std::cout << "retrieval on " << items.size() << " models, " << labels.class_names.size()
            << " classes (" << cla_path.filename().string() << "), query's own model " << own
            << "\n";
  for (const std::string& n : notes) std::cout << n << "\n";
  int variant_width = 20;
  for (const Record& r : records)
    variant_width = std::max(variant_width, static_cast<int>(r.variant.size()) + 1);
  std::cout << std::left << std::setw(9) << "method" << std::setw(variant_width) << "variant"
            << std::setw(12) << "mode" << std::setw(7) << "omega" << std::right << std::setw(8)
            << "queries" << std::setw(7) << "nn" << std::setw(7) << "ft" << std::setw(7) << "st"
            << std::setw(7) << "e" << std::setw(7) << "dcg" << std::setw(9) << "P@0.05"
            << "\n";
  for (const Record& r : records) {
    const auto& s = r.result.micro;
    std::cout << std::left << std::setw(9) << r.method << std::setw(variant_width)
              << (r.method == "capset" ? r.variant : "-") << std::setw(12) << r.mode << std::setw(7)
              << r.omega << std::right << std::setw(8) << r.result.queries.size() << std::setw(7)
              << Fixed(s.nn) << std::setw(7) << Fixed(s.first_tier) << std::setw(7)
              << Fixed(s.second_tier) << std::setw(7) << Fixed(s.e_measure) << std::setw(7)
              << Fixed(s.dcg) << std::setw(9) << Fixed(s.precision_at_recall[0]) << "\n";
  }
  for (const Record& r : records) {
    if (!r.note.empty())
      std::cout << "  " << r.method << " " << (r.method == "capset" ? r.variant + " " : "")
                << r.mode << " " << r.omega << ": " << r.note << "\n";
  }

  // JSON.
  nlohmann::json out;
  out["records"] = nlohmann::json::array();
  for (const Record& r : records) {
    nlohmann::json j = ScoresJson(r.result.micro);
    j["method"] = r.method;
    j["mode"] = r.mode;
    j["omega"] = r.omega;
    j["own_model"] = own;
    if (r.method == "capset") j["variant"] = r.variant;
    if (!r.query.empty()) j["query"] = r.query;
    j["queries"] = r.result.queries.size();
    j["macro"] = ScoresJson(r.result.macro);
    // The share of queries with a model of their class in the top K (own model left out as
    // above): what a re-ranker of the top K can at best put first.
    nlohmann::json recall;
    for (int k : {1, 5, 10, 20, 40})
      recall[std::to_string(k)] = capgrasp::eval::RecallAtK(labels, r.result, k);
    j["recall_at_k"] = recall;
    if (!r.note.empty()) j["note"] = r.note;
    if (auto it = matrix_files.find(&r); it != matrix_files.end()) j["distances"] = it->second;
    out["records"].push_back(j);
  }
  out["dataset"] = {{"db", db_path.string()},
                    {"classes", cla_path.string()},
                    {"models", items.size()},
                    {"num_classes", labels.class_names.size()},
                    {"cla_ids_not_in_release", missing.size()}};
  {
    std::ofstream f(json_path);
    f << std::setw(2) << out << "\n";
    f.close();
    if (!f) throw capgrasp::Error(capgrasp::ErrorKind::kIo, "cannot write " + json_path.string());
  }

  // Plot.
  std::vector<capgrasp::eval::PlotCurve> curves;
  for (const Record& r : records) {
    capgrasp::eval::PlotCurve c{.label = CurveLabel(r), .recall = {}, .precision = {}, .error = {}};
    for (int j = 0; j < capgrasp::eval::kRecallLevels; ++j) {
      c.recall.push_back((j + 1) / 20.0);
      c.precision.push_back(r.result.micro.precision_at_recall[j]);
    }
    curves.push_back(std::move(c));
  }
  const std::string title = "Precision / recall: " + cla_path.stem().string() + ", " +
                            (mode == "scan"     ? "scan queries"
                             : mode == "capset" ? "CapSet vs CapSet"
                                                : "full models") +
                            ", own model " + (keep ? "kept" : "left out");
  capgrasp::eval::WritePrecisionRecallPng(plot_path, curves, {.title = title});
  std::cout << "wrote " << json_path.string() << " and " << plot_path.string() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  for (const std::string& a : args) {
    if (a == "--help" || a == "-h") {
      std::cout << kUsage << capgrasp::eval_cli::kAlignmentUsage << capgrasp::eval_cli::kRepairUsage
                << capgrasp::eval_cli::kGraspingUsage << capgrasp::eval_cli::kGraspingReportUsage;
      return 0;
    }
  }
  try {
    if (args.empty()) throw UsageError{"no arguments"};
    if (args[0] == "retrieval") return RunRetrieval({args.begin() + 1, args.end()});
    if (args[0] == "alignment")
      return capgrasp::eval_cli::RunAlignment({args.begin() + 1, args.end()});
    if (args[0] == "repair") return capgrasp::eval_cli::RunRepair({args.begin() + 1, args.end()});
    if (args[0] == "grasping")
      return capgrasp::eval_cli::RunGrasping({args.begin() + 1, args.end()});
    if (args[0] == "grasping-report")
      return capgrasp::eval_cli::RunGraspingReport({args.begin() + 1, args.end()});
    throw UsageError{"unknown command '" + args[0] +
                     "' (known: retrieval, alignment, repair, grasping, grasping-report)"};
  } catch (const UsageError& e) {
    std::cerr << "capgrasp-eval: " << e.message << "\n(see capgrasp-eval --help)\n";
    return 2;
  } catch (const capgrasp::Error& e) {
    std::cerr << "capgrasp-eval: " << capgrasp::ErrorKindName(e.kind()) << ": " << e.what() << "\n";
    return e.kind() == capgrasp::ErrorKind::kInvalidInput ? 2 : 1;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-eval: " << e.what() << "\n";
    return 1;
  }
}
