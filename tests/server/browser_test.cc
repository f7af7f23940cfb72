// The viewer in a real browser (tests/browser/viewer_test.mjs: Debian's chromium, headless,
// driven by the pinned puppeteer-core) against capgrasp-serve on the small test release: the
// page loads, a query run from the page lists as many grasps as the same request answers
// directly, the canvases are drawn, the release view shows a model, no console errors. Skips,
// saying why, where no browser or no puppeteer-core is installed (make deps installs both).
#include <gtest/gtest.h>

#include <cstdlib>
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
  const fs::path script = fs::path(CAPGRASP_SOURCE_DIR) / "tests" / "browser" / "viewer_test.mjs";
  const int rc = RunCommand("node " + script.string() +
                                " --url http://127.0.0.1:" + std::to_string(server.port()) +
                                " --token " + kToken + " --modules " + modules.string() +
                                " --chromium " + chromium.string() + " 2>&1",
                            &out);
  std::cout << out;
  EXPECT_EQ(rc, 0) << out;
}

}  // namespace
}  // namespace capgrasp::testing
