// capgrasp-eval repair: every mesh of the inputs loaded as ingest loads it, once without the
// repair (the loader's degenerate-face removal, then the statistics) and once with it (load,
// RepairMesh, statistics), alternating which goes first; thread CPU time of each, so the
// ratio is measured in one run on one machine state. Reported per input: how many meshes were
// wound inward (negative signed volume), closed before and after, turned, made consistent,
// welded, and what else the repair counted.
#include "repair_eval.h"

#include <time.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "capgrasp/geometry/load.h"
#include "capgrasp/geometry/repair.h"
#include "capgrasp/geometry/stats.h"
#include "capgrasp/release/sources.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/progress.h"
#include "capgrasp/util/strings.h"

namespace capgrasp::eval_cli {

const char* const kRepairUsage = R"(
  capgrasp-eval repair --input PATH[,PATH...] [--units m|cm|mm|in|unitless] [--json OUT.json]
                       [--quiet]

Mesh repair at ingest (geometry/repair.h) over every mesh of each input (a directory, a
manifest .csv or a .cla file, as capgrasp-build reads them): meshes wound inward (negative
signed volume as loaded), closed before and after, meshes with a component turned as a whole,
made consistent, welded, with degenerate or duplicate faces dropped, non-manifold; and the
ingest CPU time with the repair against without it (load + statistics), one thread, same run.
)";

namespace {

double ThreadCpu() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double SignedVolume(const Mesh& m) {
  Eigen::Vector3d lo = m.vertices[0].cast<double>(), hi = lo;
  for (const auto& v : m.vertices) {
    lo = lo.cwiseMin(v.cast<double>());
    hi = hi.cwiseMax(v.cast<double>());
  }
  const Eigen::Vector3d c = (lo + hi) / 2;
  double v6 = 0;
  for (const auto& t : m.triangles)
    v6 +=
        (m.vertices[t[0]].cast<double>() - c)
            .dot((m.vertices[t[1]].cast<double>() - c).cross(m.vertices[t[2]].cast<double>() - c));
  return v6 / 6;
}

struct Summary {
  std::size_t meshes = 0, failed = 0;
  std::size_t inward = 0, closed_before = 0, closed_after = 0, closed_inward = 0;
  std::size_t turned = 0, made_consistent = 0, welded = 0, degenerate = 0, duplicate = 0;
  std::size_t non_manifold = 0, conflicting = 0, open_after = 0;
  std::size_t faces_flipped = 0, vertices_welded = 0, faces_in = 0;
  double plain_cpu = 0, repair_cpu = 0, repair_only_cpu = 0;
};

}  // namespace

int RunRepair(const std::vector<std::string>& argv) {
  const CliArgs args = ParseCliArgs(argv, {"--input", "--units", "--json"}, {"--quiet"});
  const std::vector<std::string> inputs = SplitString(args.Required("--input"), ',');
  if (inputs.empty()) throw UsageError{"--input: empty list"};
  release::SourceOptions so;
  if (auto u = args.Get("--units")) so.directory_units = ParseLengthUnit(*u);
  const bool quiet = args.Has("--quiet");
  nlohmann::json out = nlohmann::json::array();
  Summary total;
  std::printf("%-40s %6s %6s %7s %7s %6s %6s %6s %6s %6s %6s %8s\n",
              "input",
              "meshes",
              "inward",
              "closed",
              "->",
              "turned",
              "consis",
              "welded",
              "degen",
              "dup",
              "nonman",
              "cpu x");
  for (const std::string& input : inputs) {
    const release::Sources sources = release::DiscoverSources({input}, so);
    Summary s;
    Progress progress("repair " + input, sources.items.size(), quiet);
    for (std::size_t i = 0; i < sources.items.size(); ++i) {
      const release::SourceItem& item = sources.items[i];
      MeshLoadOptions load;
      load.units = item.units;
      if (!IsMetric(item.units) || item.size_m) load.max_extent_m = 1e12, load.min_extent_m = 1e-12;
      try {
        // Without the repair: as ingest was (degenerate faces dropped by the loader).
        auto plain = [&] {
          const double t0 = ThreadCpu();
          const Mesh m = LoadMesh(item.path, load);
          const MeshStats st = ComputeMeshStats(m);
          return std::make_tuple(ThreadCpu() - t0, st, SignedVolume(m));
        };
        auto repaired = [&] {
          const double t0 = ThreadCpu();
          MeshLoadOptions raw = load;
          raw.drop_degenerate_triangles = false;
          const Mesh loaded = LoadMesh(item.path, raw);
          const double t1 = ThreadCpu();
          RepairStats rs;
          const Mesh m = RepairMesh(loaded, RepairOptions{}, &rs);
          rs.seconds = ThreadCpu() - t1;  // CPU, not wall time, like the rest
          const MeshStats st = ComputeMeshStats(m);
          return std::make_tuple(ThreadCpu() - t0, st, rs);
        };
        // Alternate the order so neither gets the warm file cache every time.
        decltype(plain()) a;
        decltype(repaired()) b;
        if (i % 2 == 0) {
          a = plain();
          b = repaired();
        } else {
          b = repaired();
          a = plain();
        }
        const auto& [plain_cpu, before, volume] = a;
        const auto& [repair_cpu, after, rs] = b;
        ++s.meshes;
        s.inward += volume < 0;
        s.closed_before += before.closed;
        s.closed_inward += before.closed && volume < 0;
        s.closed_after += after.closed;
        s.open_after += !after.closed;
        s.turned += rs.components_reversed > 0;
        s.made_consistent += rs.components_made_consistent > 0;
        s.welded += rs.vertices_welded > 0;
        s.degenerate += rs.degenerate_faces > 0;
        s.duplicate += rs.duplicate_faces > 0;
        s.non_manifold += rs.non_manifold_edges > 0;
        s.conflicting += rs.conflicting_edges > 0;
        s.faces_flipped += rs.faces_flipped;
        s.vertices_welded += rs.vertices_welded;
        s.faces_in += rs.input_triangles;
        s.plain_cpu += plain_cpu;
        s.repair_cpu += repair_cpu;
        s.repair_only_cpu += rs.seconds;
      } catch (const Error& e) {
        ++s.failed;
        if (!quiet) std::cerr << item.path.string() << ": " << e.what() << "\n";
      }
      progress.Advance();
    }
    progress.Finish();
    std::printf("%-40s %6zu %6zu %7zu %7zu %6zu %6zu %6zu %6zu %6zu %6zu %8.3f\n",
                input.substr(input.size() > 40 ? input.size() - 40 : 0).c_str(),
                s.meshes,
                s.inward,
                s.closed_before,
                s.closed_after,
                s.turned,
                s.made_consistent,
                s.welded,
                s.degenerate,
                s.duplicate,
                s.non_manifold,
                s.plain_cpu > 0 ? s.repair_cpu / s.plain_cpu : 0.0);
    std::printf(
        "  %zu faces flipped of %zu, %zu vertices welded, %zu closed ones wound inward, "
        "%zu with conflicting edges; ingest CPU %.2f s without repair, %.2f s with "
        "(repair alone %.2f s), %zu failed to load\n",
        s.faces_flipped,
        s.faces_in,
        s.vertices_welded,
        s.closed_inward,
        s.conflicting,
        s.plain_cpu,
        s.repair_cpu,
        s.repair_only_cpu,
        s.failed);
    out.push_back({{"input", input},
                   {"meshes", s.meshes},
                   {"failed", s.failed},
                   {"negative_signed_volume", s.inward},
                   {"closed_before", s.closed_before},
                   {"closed_and_inward_before", s.closed_inward},
                   {"closed_after", s.closed_after},
                   {"meshes_turned", s.turned},
                   {"meshes_made_consistent", s.made_consistent},
                   {"meshes_welded", s.welded},
                   {"meshes_with_degenerate_faces", s.degenerate},
                   {"meshes_with_duplicate_faces", s.duplicate},
                   {"meshes_non_manifold", s.non_manifold},
                   {"meshes_with_conflicting_edges", s.conflicting},
                   {"faces_flipped", s.faces_flipped},
                   {"faces_in", s.faces_in},
                   {"vertices_welded", s.vertices_welded},
                   {"ingest_cpu_s_without_repair", s.plain_cpu},
                   {"ingest_cpu_s_with_repair", s.repair_cpu},
                   {"repair_s", s.repair_only_cpu},
                   {"ratio", s.plain_cpu > 0 ? s.repair_cpu / s.plain_cpu : 0.0}});
  }
  if (auto path = args.Get("--json")) {
    std::ofstream f(*path);
    if (!f) ThrowIo(*path + ": cannot write");
    f << out.dump(2) << "\n";
  }
  return 0;
}

}  // namespace capgrasp::eval_cli
