// The builder binary as the release tests run it: its path, a count query on a release that may
// not exist yet, a build started in the background and one killed midway.
#pragma once

#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "capgrasp/store/sqlite.h"
#include "test_support.h"

namespace capgrasp::testing {

inline std::string BuildBinary() { return (BinaryDir() / "builder/capgrasp-build").string(); }

// The first column of the first row of `sql` on `path`; 0 when the file or table is not there yet.
inline std::int64_t CountRows(const std::filesystem::path& path, const std::string& sql) {
  try {
    store::Database db(path, store::Database::Mode::kReadOnly);
    auto st = db.Prepare(sql);
    return st.Step() ? st.Int(0) : 0;
  } catch (const std::exception&) {
    return 0;  // not created yet
  }
}

// capgrasp-build with `args`, started in a child process; returns its pid.
inline pid_t StartBuild(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    const std::string bin = BuildBinary();
    argv.push_back(const_cast<char*>(bin.c_str()));
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(bin.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

// Starts capgrasp-build with `args` and kills it (SIGKILL) once `sql` on `db` counts at least
// one row (or after 3 minutes); returns that count then, -1 when the build finished first.
inline int KillWhen(const std::vector<std::string>& args,
                    const std::filesystem::path& db,
                    const std::string& sql) {
  const pid_t pid = StartBuild(args);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(3);
  while (std::chrono::steady_clock::now() < deadline && CountRows(db, sql) < 1)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  if (!WIFSIGNALED(status)) return -1;
  return static_cast<int>(CountRows(db, sql));
}

}  // namespace capgrasp::testing
