// capgrasp-query: the query server's command-line client. Posts depth PNGs (with their
// capgrasp-depth sidecars, or parts named in a request JSON) as multipart/form-data, prints the
// ranked grasps as a table and writes a picture of the best ones. Flags and I/O only.

#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>

#include "capgrasp/query/scan_cap.h"
#include "capgrasp/serve/depth_sidecar.h"
#include "capgrasp/serve/plan_picture.h"
#include "capgrasp/store/release_store.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/sensor.h"
#include "capgrasp/views/shaded_render.h"

// clang-format off
#include <httplib.h>  // last: its <resolv.h> defines _res, which breaks Eigen after it
// clang-format on

namespace {

using Json = nlohmann::json;

constexpr const char* kUsage =
    R"(usage: capgrasp-query [--server URL] (--depth FILE.png)... [--request FILE.json]
                      [--part NAME=FILE]... [--token-file FILE] [--db RELEASE]
                      [--picture OUT.png] [--json OUT.json]

Posts a grasp-plan request to capgrasp-serve and prints the ranked grasps.
  --server URL     default http://127.0.0.1:8080
  --depth FILE     a 16-bit depth PNG whose capgrasp-depth sidecar (FILE with .json, as
                   capgrasp-render writes it) gives intrinsics and pose; repeatable
  --request FILE   the request JSON (k, top_n, crosstest, workspace, ...; images naming
                   parts given by --part); --depth images are appended to its images
  --part NAME=FILE a body part for an image of --request
  --token-file F   send 'Authorization: Bearer <first line of F>'
  --db RELEASE     the served release, to draw the neighbours' meshes in the picture
  --picture OUT    a PNG of the best grasps with the neighbour and the scan points
  --json OUT       the answer as received
Exit status: 0 on a 200 answer, 1 on an error answer or failure, 2 for a usage error.
)";

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw capgrasp::Error(capgrasp::ErrorKind::kIo, "cannot read " + path);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

void PrintTable(const Json& a) {
  std::printf("release %s, outcome: %s, crosstest %s\n",
              a.value("release_id", "").c_str(),
              a.value("outcome", "").c_str(),
              a.value("crosstest", "").c_str());
  for (const auto& n : a["neighbours"]) {
    // The scan hull (grasps planned on the scan itself) has no distance: null.
    char distance[32] = "-";
    if (n.contains("distance") && n["distance"].is_number())
      std::snprintf(distance, sizeof distance, "%.3f", n["distance"].get<double>());
    std::printf("  neighbour %-28s class %-16s scale %.2f  distance %-5s  residual %.4f m\n",
                n.value("model", "").c_str(),
                n["class"].is_string() ? n["class"].get<std::string>().c_str() : "-",
                n.value("scale", 0.0),
                distance,
                n.value("residual_m", 0.0));
  }
  std::printf("%4s  %-24s %5s  %9s  %9s  %-26s  %-20s\n",
              "rank",
              "source",
              "scale",
              "closed",
              "mean eps",
              "position (m)",
              "approach");
  for (const auto& g : a["grasps"]) {
    const auto& p = g["grasp_pose"]["position_m"];
    const auto& d = g["approach_direction"];
    char closed[32], pos[64], app[64];
    std::snprintf(closed,
                  sizeof closed,
                  "%d/%d",
                  g["crosstest"].value("closed", 0),
                  g["crosstest"].value("tested", 0));
    std::snprintf(pos,
                  sizeof pos,
                  "%.3f %.3f %.3f",
                  p[0].get<double>(),
                  p[1].get<double>(),
                  p[2].get<double>());
    std::snprintf(app,
                  sizeof app,
                  "%.2f %.2f %.2f",
                  d[0].get<double>(),
                  d[1].get<double>(),
                  d[2].get<double>());
    std::printf("%4d  %-24s %5.2f  %9s  %9.4f  %-26s  %-20s\n",
                g.value("rank", 0),
                g["source"].value("model", "").substr(0, 24).c_str(),
                g["source"].value("scale", 0.0),
                closed,
                g["crosstest"].value("mean_epsilon", 0.0),
                pos,
                app);
  }
  const auto& t = a["times_ms"];
  std::printf(
      "times (ms): query cap %.1f, search %.1f, prepare %.1f, align %.1f, crosstest %.1f, "
      "total %.1f\n",
      t.value("query_cap", 0.0),
      t.value("search", 0.0),
      t.value("prepare", 0.0),
      t.value("align", 0.0),
      t.value("crosstest", 0.0),
      t.value("total", 0.0));
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    std::vector<std::string> depths, parts;
    std::vector<std::string> rest;
    for (std::size_t i = 0; i < args.size(); ++i) {
      if (args[i] == "--help" || args[i] == "-h") {
        std::cout << kUsage;
        return 0;
      }
      if ((args[i] == "--depth" || args[i] == "--part") && i + 1 < args.size()) {
        (args[i] == "--depth" ? depths : parts).push_back(args[i + 1]);
        ++i;
      } else {
        rest.push_back(args[i]);
      }
    }
    const capgrasp::CliArgs flags = capgrasp::ParseCliArgs(
        rest, {"--server", "--request", "--token-file", "--db", "--picture", "--json"}, {});
    const std::string server = flags.Get("--server").value_or("http://127.0.0.1:8080");
    Json request =
        flags.Get("--request") ? Json::parse(ReadFile(*flags.Get("--request"))) : Json::object();
    if (!request.contains("images")) request["images"] = Json::array();
    httplib::MultipartFormDataItems items;
    std::vector<capgrasp::DepthFrame> frames;  // for the picture's scan points
    for (std::size_t i = 0; i < depths.size(); ++i) {
      std::filesystem::path sidecar = depths[i];
      sidecar.replace_extension(".json");
      const capgrasp::serve::DepthSidecar s = capgrasp::serve::ReadDepthSidecar(sidecar);
      Json image = capgrasp::serve::RequestImageJson(s.intrinsics, s.camera_to_world);
      image["part"] = "depth" + std::to_string(i);
      request["images"].push_back(image);
      items.push_back({image["part"],
                       ReadFile(depths[i]),
                       std::filesystem::path(depths[i]).filename(),
                       "image/png"});
      frames.push_back({capgrasp::ReadDepthPng(depths[i]), s.intrinsics, s.camera_to_world});
    }
    for (const std::string& p : parts) {
      const auto eq = p.find('=');
      if (eq == std::string::npos)
        throw capgrasp::UsageError{"--part: expected NAME=FILE, got " + p};
      items.push_back({p.substr(0, eq),
                       ReadFile(p.substr(eq + 1)),
                       p.substr(eq + 1),
                       "application/octet-stream"});
    }
    if (request["images"].empty())
      throw capgrasp::UsageError{"no image: give --depth or --request"};
    items.push_back({"request", request.dump(), "request.json", "application/json"});

    httplib::Client client(server);
    client.set_read_timeout(120, 0);
    httplib::Headers headers;
    if (auto t = flags.Get("--token-file")) {
      std::string token = ReadFile(*t);
      token = token.substr(0, token.find_first_of("\r\n"));
      headers.emplace("Authorization", "Bearer " + token);
    }
    const auto res = client.Post("/v1/grasp-plans", headers, items);
    if (!res) {
      std::cerr << "capgrasp-query: no answer from " << server << " ("
                << httplib::to_string(res.error()) << ")\n";
      return 1;
    }
    if (auto out = flags.Get("--json")) std::ofstream(*out) << res->body << "\n";
    const Json answer = Json::parse(res->body, nullptr, false);
    if (res->status != 200 || answer.is_discarded()) {
      std::cerr << "capgrasp-query: HTTP " << res->status << ": " << res->body << "\n";
      return 1;
    }
    PrintTable(answer);
    if (auto picture = flags.Get("--picture")) {
      if (answer["grasps"].empty()) {
        std::cerr << "capgrasp-query: no grasp to draw (" << answer.value("outcome", "") << ")\n";
        return 0;
      }
      std::map<std::int64_t, std::shared_ptr<const capgrasp::Mesh>> meshes;
      if (auto db = flags.Get("--db")) {
        auto release = capgrasp::store::ReleaseStore::OpenReadOnly(*db);
        for (const auto& n : answer["neighbours"]) {
          const std::int64_t id = n["model_id"];
          // The scan hull (-1: grasps planned on the scan itself) has no stored mesh.
          if (id >= 0 && !meshes.count(id))
            meshes[id] = std::make_shared<const capgrasp::Mesh>(release.LoadMesh(id));
        }
      }
      std::vector<Eigen::Vector3d> points;
      for (const auto& f : frames)
        for (const auto& p : capgrasp::BackProject(f, 3)) points.push_back(p);
      const capgrasp::HandModel hand = capgrasp::LoadHand(answer.value("hand", "barrett"));
      capgrasp::WriteColourPng(*picture,
                               capgrasp::serve::PlanPicture(answer, hand, meshes, points));
      std::cout << "picture: " << *picture << "\n";
    }
    return 0;
  } catch (const capgrasp::UsageError& e) {
    std::cerr << "capgrasp-query: " << e.message << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-query: " << e.what() << "\n";
    return 1;
  }
}
