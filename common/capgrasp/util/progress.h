// Progress of long work on stderr: a bar with rate and ETA on a terminal, plain periodic lines
// otherwise (logs, CI). Thread-safe: Advance() may be called from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

namespace capgrasp {

class Progress {
 public:
  // `label` names the work ("render"); `total` items; `out` defaults to stderr.
  // `quiet` prints nothing (tests).
  Progress(std::string label, std::size_t total, bool quiet = false, std::FILE* out = stderr);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void Advance(std::size_t n = 1);
  // Prints the final line (once); called by the destructor if not before.
  void Finish();
  double ElapsedSeconds() const;

 private:
  void Print(bool final);

  std::string label_;
  std::size_t total_;
  bool quiet_;
  std::FILE* out_;
  bool tty_;
  std::atomic<std::size_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_print_;
  std::mutex mutex_;
  bool finished_ = false;
};

}  // namespace capgrasp
