#include "test_support.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>

namespace capgrasp::testing {
namespace {

// Per process, so test binaries running at the same time never share files.
std::filesystem::path ScratchRoot() {
  return std::filesystem::temp_directory_path() / "capgrasp-tests" / std::to_string(getpid());
}

// Removes this process's scratch files at exit when every test passed (kept otherwise, for
// inspection).
class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override {
    if (::testing::UnitTest::GetInstance()->Passed()) {
      std::error_code ec;
      std::filesystem::remove_all(ScratchRoot(), ec);
    }
  }
};
[[maybe_unused]] ::testing::Environment* const kScratchCleanup =
    ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

}  // namespace

std::filesystem::path SharedData() {
  if (const char* env = std::getenv("CAPGRASP_SHARED_DATA"); env && *env) {
    return std::filesystem::exists(env) ? std::filesystem::path(env) : std::filesystem::path();
  }
  std::filesystem::path p = CAPGRASP_DEFAULT_SHARED_DATA;
  return std::filesystem::exists(p) ? p : std::filesystem::path();
}

std::filesystem::path ScratchDir(const std::string& name) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string tag = info ? std::string(info->test_suite_name()) + "." + info->name() : "test";
  for (char& c : tag)
    if (c == '/') c = '_';
  auto dir = ScratchRoot() / tag / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::filesystem::path BinaryDir() {
  if (const char* env = std::getenv("CAPGRASP_BINARY_DIR"); env && *env) return env;
  return CAPGRASP_BINARY_DIR;
}

}  // namespace capgrasp::testing

#include <sys/wait.h>

#include <cstdio>
#include <fstream>
#include <random>

namespace capgrasp::testing {

void WriteOff(const Mesh& mesh, const std::filesystem::path& path, double scale) {
  std::ofstream out(path);
  out << "OFF\n" << mesh.vertices.size() << " " << mesh.triangles.size() << " 0\n";
  out.precision(9);
  for (const auto& v : mesh.vertices)
    out << v.x() * scale << " " << v.y() * scale << " " << v.z() * scale << "\n";
  for (const auto& t : mesh.triangles) out << "3 " << t[0] << " " << t[1] << " " << t[2] << "\n";
}

Mesh HalfReversed(const Mesh& mesh, unsigned seed) {
  Mesh out = mesh;
  std::mt19937 rng(seed);
  for (auto& t : out.triangles)
    if (rng() & 1) std::swap(t[1], t[2]);
  return out;
}

void WriteBytes(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

int RunCommand(const std::string& command, std::string* output) {
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  char buf[4096];
  std::string text;
  while (std::size_t n = fread(buf, 1, sizeof buf, pipe)) text.append(buf, n);
  const int status = pclose(pipe);
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace capgrasp::testing
