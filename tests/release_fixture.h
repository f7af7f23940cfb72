// A small complete release built once from generated meshes (3 cans, 3 boxes, 2 balls at real
// sizes), shared by the tests of the server and of the evaluation: reused by every test process
// through a lock file, rebuilt when the builder binary changes.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "capgrasp/geometry/mesh.h"
#include "test_support.h"

namespace capgrasp::testing {

namespace fs = std::filesystem;

// The release: 3 cans, 3 boxes, 2 balls (metres, real sizes). The left-out model is another
// can, of proportions none of the three has.
inline fs::path SharedRelease() {
  const fs::path dir = BinaryDir() / "test-data" / "server";
  fs::create_directories(dir);
  const fs::path db = dir / "release.db";
  const int lock = ::open((dir / "lock").c_str(), O_CREAT | O_RDWR, 0644);
  EXPECT_GE(lock, 0);
  ::flock(lock, LOCK_EX);
  // Rebuilt whenever the builder binary changes (its size and time stamp are the key), so a
  // builder change is never tested against a release an older builder wrote.
  const fs::path builder = BinaryDir() / "builder" / "capgrasp-build";
  const std::string key = std::to_string(fs::file_size(builder)) + " " +
                          std::to_string(fs::last_write_time(builder).time_since_epoch().count()) +
                          "\n";
  std::string stored;
  if (std::ifstream done(dir / "release.done"); done)
    stored.assign(std::istreambuf_iterator<char>(done), std::istreambuf_iterator<char>());
  if (stored != key) {
    fs::remove(dir / "release.done");
    fs::remove(db);
    std::ofstream csv(dir / "manifest.csv");
    csv << "name,mesh,units,class\n";
    struct Item {
      std::string name, cls;
      Mesh mesh;
    };
    const std::vector<Item> items = {
        {"can_a", "can", MakeCylinder(0.030, 0.120)},
        {"can_b", "can", MakeCylinder(0.042, 0.100)},
        {"can_c", "can", MakeCylinder(0.026, 0.085)},
        {"box_a", "box", MakeBox({0.060, 0.080, 0.100})},
        {"box_b", "box", MakeBox({0.050, 0.050, 0.130})},
        {"box_c", "box", MakeBox({0.090, 0.070, 0.040})},
        {"ball_a", "ball", MakeSphere(0.035)},
        {"ball_b", "ball", MakeSphere(0.050)},
    };
    for (const Item& i : items) {
      WriteOff(i.mesh, dir / (i.name + ".off"));
      csv << i.name << "," << i.name << ".off,m," << i.cls << "\n";
    }
    csv.close();
    std::string out;
    const int rc = RunCommand(
        builder.string() + " --input " + (dir / "manifest.csv").string() + " --out " + db.string() +
            " --codebook-words 60 --codebook-knn 30 --grasp-trials 150 --grasps-per-instance 8"
            " --scales 0.75,1,1.25 --jobs 2 --quiet",
        &out);
    EXPECT_EQ(rc, 0) << out;
    if (rc == 0) std::ofstream(dir / "release.done") << key;
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  return db;
}

}  // namespace capgrasp::testing
