// Helpers shared by all test binaries: where ../shared/data is, scratch directories.
#pragma once

#include <filesystem>
#include <string>

namespace capgrasp::testing {

// ../shared/data beside the project (or $CAPGRASP_SHARED_DATA); empty path when absent.
std::filesystem::path SharedData();

// A fresh, empty directory under the system temp dir, unique to this process and test; all of
// them are removed at exit of the test binary when every test passed (kept otherwise).
std::filesystem::path ScratchDir(const std::string& name);

// Directory holding the built binaries (capgrasp-build, capgrasp-render, ...).
std::filesystem::path BinaryDir();

}  // namespace capgrasp::testing

// Skips the current test, saying why, when ../shared/data (or a path below it) is absent.
#define CAPGRASP_REQUIRE_SHARED_DATA(rel)                                    \
  do {                                                                       \
    if (::capgrasp::testing::SharedData().empty() ||                         \
        !std::filesystem::exists(::capgrasp::testing::SharedData() / (rel))) \
      GTEST_SKIP() << "shared data not found: ../shared/data/" << (rel)      \
                   << " (set CAPGRASP_SHARED_DATA to run this test)";        \
  } while (0)

#include "capgrasp/geometry/mesh.h"

namespace capgrasp::testing {
// Writes a mesh as an ASCII OFF file (coordinates multiplied by `scale`).
void WriteOff(const Mesh& mesh, const std::filesystem::path& path, double scale = 1.0);
// The mesh with a seeded random half of its faces' windings reversed.
Mesh HalfReversed(const Mesh& mesh, unsigned seed);
// Writes raw bytes to a file.
void WriteBytes(const std::filesystem::path& path, const std::string& bytes);
// Runs a shell command, returning its exit status; stdout+stderr go to *output when given.
int RunCommand(const std::string& command, std::string* output = nullptr);
}  // namespace capgrasp::testing
