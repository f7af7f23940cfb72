// priors: the hub correction's fit priors (align/fit_priors.h). Each model is scanned by the
// simulated sensor as the scan benchmark scans it (the ring of cameras of each nominal solid
// angle around each of its bounding-box face directions, noise on), each scan searched against
// the release without the model (eq. 1 at the scan's estimated solid angle, as a query is) and
// its top K verified (align/verify.h); the verified scores each candidate got are stored per
// (scanned model, solid angle, candidate). Needs bags for every model of the release (every
// model is a candidate) and every model prepared for alignment at once (a few MB each).
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>

#include "capgrasp/align/aligner.h"
#include "capgrasp/align/fit_priors.h"
#include "capgrasp/align/verify.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/query/scan_cameras.h"
#include "capgrasp/release/neighbours.h"
#include "capgrasp/release/per_model_stage.h"
#include "capgrasp/store/features_store.h"
#include "capgrasp/store/fit_priors_store.h"
#include "capgrasp/views/embree_scene.h"

namespace capgrasp::release {
namespace {

// Scan k of the model called `name` at `omega`: by name, not id, so a work-directory build
// (whose shards hold the models under their plan ids) draws the same scans; apart from the scan
// benchmark's seeds and the sensor views'.
std::uint64_t PriorScanSeed(const std::string& name, SolidAngle omega, int k) {
  std::uint64_t h = 0xF17B1A5ull;
  for (unsigned char c : name) h = (h ^ c) * 0x100000001B3ull;  // FNV-1a
  return MixSeed(MixSeed(h) ^ (static_cast<std::uint64_t>(omega) << 16) ^
                 (static_cast<std::uint64_t>(k) << 8));
}

// What one model's scans gave, and how many scans could not be used (nothing seen, too few
// points to fit).
struct PriorRows {
  std::vector<store::FitPriorRecord> rows;
  int scans = 0, unusable = 0;
};

class PriorsStage final : public PerModelStage {
 public:
  std::string_view name() const override { return store::kPriorsStage; }
  std::vector<std::string_view> depends_on() const override { return {"bags"}; }

  std::size_t Run(StageContext& context) const override {
    const BuildOptions& options = context.options;
    auto& release = context.release;
    options.priors.Validate();
    RequireEveryModelBagged(context, *this);
    const CandidateBags all = LoadCandidateBags(release.db());
    std::vector<std::int64_t> ids;  // models with bags and without priors
    for (auto id : ModelsToDo(context, *this))
      if (std::binary_search(all.ids.begin(), all.ids.end(), id)) ids.push_back(id);
    if (ids.empty()) return 0;
    if (all.ids.size() < 2) ThrowInvalid("priors: the release needs at least two models");
    const auto codebook = store::LoadCodebook(release.db());
    if (!codebook) ThrowInvalid("priors: the release has no codebook; run the codebook stage");
    const Quantiser quantiser(*codebook);
    const QueryCapOptions query_options = ReleaseParametersFor(options).QueryOptions();
    align::VerifyOptions verify;
    verify.top_k = options.priors.top_k;

    // The search, as the query server's: one index per standard solid angle over every model.
    std::vector<CapIndex> indexes;
    for (SolidAngle omega : kStandardSolidAngles) {
      CapIndex index(all.bags.front().front().num_bits());
      for (const auto& bags : all.bags) index.Add(MakeCapSet(bags, omega));
      indexes.push_back(std::move(index));
    }
    // Every candidate prepared for verification once. One that cannot be prepared is left out
    // of every ranking (named on stderr); its own scans are still verified.
    EmbreeDevice device("threads=1");
    std::vector<std::optional<align::AlignModel>> models(all.ids.size());
    std::vector<std::string> errors(all.ids.size());
    std::size_t unprepared = 0;
    {
      Progress progress("priors: prepare models", all.ids.size(), options.quiet);
      struct Loaded {
        Mesh mesh;
        MeshStats stats;
        std::vector<Eigen::Vector3d> directions;
      };
      const std::size_t batch = static_cast<std::size_t>(std::max(4, 2 * context.jobs));
      for (std::size_t begin = 0; begin < all.ids.size(); begin += batch) {
        const std::size_t end = std::min(all.ids.size(), begin + batch);
        std::vector<Loaded> loaded;
        for (std::size_t i = begin; i < end; ++i)
          loaded.push_back({release.LoadMesh(all.ids[i]),
                            release.Model(all.ids[i]).stats,
                            StoredViewDirections(release, all.ids[i])});
        context.pool.ParallelFor(end - begin, [&](std::size_t k) {
          try {
            models[begin + k] = align::PrepareModel(
                device, loaded[k].mesh, loaded[k].stats, loaded[k].directions, all.bags[begin + k]);
          } catch (const Error& e) {
            models[begin + k].reset();
            errors[begin + k] = e.what();
          }
        });
        for (std::size_t i = begin; i < end; ++i) {
          if (!models[i]) ++unprepared;
          progress.Advance();
        }
      }
      progress.Finish();
    }
    for (std::size_t i = 0; i < all.ids.size(); ++i)
      if (!models[i])
        std::fprintf(stderr,
                     "priors: model %lld is no candidate (it cannot be prepared for alignment: "
                     "%s)\n",
                     static_cast<long long>(all.ids[i]),
                     errors[i].c_str());

    // The top K among the prepared candidates.
    const int search_k = verify.top_k + static_cast<int>(unprepared);
    struct Input {
      std::int64_t id = 0;
      std::string name;
      int index = 0;  // into all.ids
      Mesh mesh;
    };
    int total_scans = 0, total_unusable = 0;
    const std::size_t done = RunPerModel<Input, PriorRows>(
        context,
        *this,
        ids,
        [&](std::int64_t id) {
          const auto at = std::lower_bound(all.ids.begin(), all.ids.end(), id) - all.ids.begin();
          return Input{id, release.Model(id).name, static_cast<int>(at), release.LoadMesh(id)};
        },
        [&](const Input& in) {
          return ScanModel(in.id,
                           in.name,
                           in.index,
                           in.mesh,
                           device,
                           quantiser,
                           query_options,
                           verify,
                           indexes,
                           models,
                           all.ids,
                           search_k,
                           options.priors);
        },
        [&](std::int64_t id, PriorRows& out, double seconds) {
          store::InsertFitPriors(release.db(), id, out.rows, seconds);
          total_scans += out.scans;
          total_unusable += out.unusable;
        });
    if (total_unusable > 0 && !options.quiet)
      std::fprintf(stderr,
                   "priors: %d of %d simulated scans saw too little of their model to be "
                   "verified (left out)\n",
                   total_unusable,
                   total_scans);
    return done;
  }

 private:
  static PriorRows ScanModel(std::int64_t id,
                             const std::string& name,
                             int self,
                             Mesh mesh,
                             const EmbreeDevice& device,
                             const Quantiser& quantiser,
                             const QueryCapOptions& query_options,
                             const align::VerifyOptions& verify,
                             const std::vector<CapIndex>& indexes,
                             const std::vector<std::optional<align::AlignModel>>& models,
                             const std::vector<std::int64_t>& model_ids,
                             int search_k,
                             const PriorOptions& priors) {
    // At the size the scan benchmark scans it (a unitless collection at a graspable size).
    MeshStats stats = ComputeMeshStats(mesh);
    const double radius_m = SensorScanRadiusM(stats.sphere_radius_m);
    if (radius_m != stats.sphere_radius_m) {
      mesh.Scale(radius_m / stats.sphere_radius_m);
      stats = ComputeMeshStats(mesh);
    }
    const EmbreeScene scene(device, mesh);
    SensorNoise noise;  // the default sensor model
    noise.enabled = true;
    std::map<std::pair<SolidAngle, std::int64_t>, align::FitPriors::Sums> sums;
    PriorRows out;
    for (SolidAngle omega : priors.omegas)
      for (int k = 0; k < priors.centres; ++k) {
        ++out.scans;
        const std::vector<Eigen::Vector3d> dirs =
            RingCameraDirections(BoxFaceDirection(stats, k), omega);
        const std::vector<DepthFrame> frames = SimulateSensorScan(scene,
                                                                  stats.sphere_center,
                                                                  stats.sphere_radius_m,
                                                                  dirs,
                                                                  PriorScanSeed(name, omega, k),
                                                                  noise);
        QueryCap q;
        std::optional<align::VerifySource> source;
        try {
          const ScanFrames scan = PrepareScanFrames(frames);
          q = BuildQueryCap(scan, quantiser, query_options);
          source = align::MakeVerifySource(align::ScanSource(scan, q), verify);
        } catch (const Error& e) {
          if (e.kind() != ErrorKind::kInvalidInput) throw;
          ++out.unusable;  // nothing seen, or too few points to fit
          continue;
        }
        std::vector<CapMatch> matches;
        std::vector<const align::AlignModel*> prepared;
        for (const CapMatch& m :
             indexes.at(static_cast<std::size_t>(q.omega)).Search(q.cap, search_k, self)) {
          if (!models[static_cast<std::size_t>(m.model)]) continue;
          matches.push_back(m);
          prepared.push_back(&*models[static_cast<std::size_t>(m.model)]);
          if (static_cast<int>(matches.size()) == verify.top_k) break;
        }
        for (const align::VerifiedMatch& v : align::Rerank(*source, matches, prepared, verify)) {
          if (!std::isfinite(v.fit) || !std::isfinite(v.score)) continue;
          auto& s = sums[{q.omega, model_ids[static_cast<std::size_t>(v.match.model)]}];
          s.sum += v.score;
          s.sum2 += v.score * v.score;
          ++s.count;
        }
      }
    for (const auto& [key, s] : sums)
      out.rows.push_back({id, key.first, key.second, s.count, s.sum, s.sum2});
    return out;
  }
};

}  // namespace

std::unique_ptr<Stage> MakePriorsStage() { return std::make_unique<PriorsStage>(); }

}  // namespace capgrasp::release
