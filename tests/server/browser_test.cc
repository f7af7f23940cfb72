// The viewer in a real browser (tests/browser/viewer_test.mjs: Debian's chromium, headless,
// driven by the pinned puppeteer-core) against capgrasp-serve on the small test release: the
// page loads, a query run from the page lists as many grasps as the same request answers
// directly, depth PNGs with their sidecars picked in the page plan as they do posted directly,
// the canvases are drawn, the release view shows a model, no console errors. Skips,
// saying why, where no browser or no puppeteer-core is installed (make deps installs both).
#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iostream>

#include "server_harness.h"

namespace capgrasp::testing {
namespace {

TEST(Browser, ViewerQueryAndReleaseViewsInChromium) {
  const char* env = std::getenv("CAPGRASP_CHROMIUM");
  const fs::path chromium = env && *env ? fs::path(env) : fs::path("/usr/bin/chromium");
  if (::access(chromium.c_str(), X_OK) != 0)
    GTEST_SKIP() << "no browser at " << chromium
                 << " (make deps installs Debian's chromium; or set CAPGRASP_CHROMIUM)";
  std::string out;
  if (RunCommand("node --version", &out) != 0)
    GTEST_SKIP() << "no node to drive the browser (make deps installs Debian's npm)";
  const fs::path modules = fs::path(CAPGRASP_SOURCE_DIR) / "server" / "viewer" / "node_modules";
  if (!fs::exists(modules / "puppeteer-core" / "package.json"))
    GTEST_SKIP() << "puppeteer-core is not installed in " << modules
                 << " (make deps runs npm ci there)";
  const fs::path db = SharedRelease();
  ServerProcess server(db);
  ASSERT_GT(server.port(), 0);
  // Depth PNGs with their capgrasp-depth sidecars, as capgrasp-render writes them, for the
  // page's file picker; the expected count is the same scan posted directly.
  const Scan scan = RenderScan(Posed(LeftOutCan(), ObjectPose()), Eigen::Vector3d(1, 0.3, 0.4));
  const fs::path depth_dir = ScratchDir("browser_depth");
  for (std::size_t i = 0; i < scan.pngs.size(); ++i) {
    const std::string name = "depth" + std::to_string(i);
    std::ofstream(depth_dir / (name + ".png"), std::ios::binary) << scan.pngs[i];
    const Json& image = scan.request["images"][i];
    const Json& K = image["camera_info"]["K"];
    const Json& m = image["camera_to_world"]["matrix"];
    Json rows = Json::array();
    for (int r = 0; r < 4; ++r)
      rows.push_back({m[4 * r], m[4 * r + 1], m[4 * r + 2], m[4 * r + 3]});
    std::ofstream(depth_dir / (name + ".json")) << Json{
        {"format", "capgrasp-depth"},
        {"depth_png", name + ".png"},
        {"intrinsics",
         {{"width", image["camera_info"]["width"]},
          {"height", image["camera_info"]["height"]},
          {"fx", K[0]},
          {"fy", K[4]},
          {"cx", K[2]},
          {"cy", K[5]}}},
        {"camera_to_world", rows}}.dump();
  }
  Scan direct = scan;
  direct.request["top_n"] = 10;  // what the page asks
  auto res = server.Client().Post("/v1/grasp-plans", ServerProcess::Auth(), Items(direct));
  ASSERT_TRUE(res && res->status == 200) << (res ? res->body : "no answer");
  // The direct answer's source models by rank, which the page's list must show.
  std::string expected;
  const Json answer = Json::parse(res->body);
  for (const Json& g : answer["grasps"])
    expected += (expected.empty() ? "" : ",") + g["source"]["model"].get<std::string>();
  ASSERT_FALSE(expected.empty());
  const fs::path script = fs::path(CAPGRASP_SOURCE_DIR) / "tests" / "browser" / "viewer_test.mjs";
  const int rc = RunCommand("node " + script.string() +
                                " --url http://127.0.0.1:" + std::to_string(server.port()) +
                                " --token " + kToken + " --modules " + modules.string() +
                                " --chromium " + chromium.string() + " --depth-dir " +
                                depth_dir.string() + " --depth-expected " + expected + " 2>&1",
                            &out);
  std::cout << out;
  EXPECT_EQ(rc, 0) << out;
}

}  // namespace
}  // namespace capgrasp::testing
