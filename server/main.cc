// capgrasp-serve: the query server. Flags, signals and start-up only; the HTTP layer is
// http_server.h, the work plan/pipeline.h.
#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <thread>

#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"
#include "http_server.h"

namespace {

constexpr const char* kUsage =
    R"(usage: capgrasp-serve --db RELEASE [options]

Serves grasp plans for depth images of unseen objects from a capgrasp release (opened
read-only). API: GET /v1/openapi.json, docs/api.md.

  --db FILE             the release file
  --host ADDR           address to bind (default 127.0.0.1: loopback only)
  --port N              port (default 8080; 0: any free port, printed at start)
  --threads N           request threads (default: the hardware's)
  --plan-threads N      threads one request's alignments, live cross-tests and scan
                        checks share (a pool of all requests; default: the hardware's;
                        1: each request on its own thread)
  --token-file FILE     require 'Authorization: Bearer <first line of FILE>' on every
                        route but /v1/health
  --memory-mib N        budget of prepared models in memory (default 1024)
  --max-body-mib N      request body limit (default 64)
  --max-images N        images per request (default 64)
  --max-image-size WxH  largest image (default 4096x4096)
  --request-timeout-s X time limit of one request (default 30)
  --help

SIGTERM or SIGINT: stop accepting, answer the requests in flight, exit 0.
)";

std::string ReadToken(const std::string& path) {
  std::ifstream file(path);
  if (!file) throw capgrasp::Error(capgrasp::ErrorKind::kIo, "--token-file: cannot read " + path);
  std::string token;
  std::getline(file, token);
  while (!token.empty() && (token.back() == '\r' || token.back() == ' ')) token.pop_back();
  if (token.empty()) throw capgrasp::UsageError{"--token-file: " + path + " holds no token"};
  return token;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    std::vector<std::string> args(argv + 1, argv + argc);
    for (const auto& a : args)
      if (a == "--help" || a == "-h") {
        std::cout << kUsage;
        return 0;
      }
    const capgrasp::CliArgs flags = capgrasp::ParseCliArgs(args,
                                                           {"--db",
                                                            "--host",
                                                            "--port",
                                                            "--threads",
                                                            "--plan-threads",
                                                            "--token-file",
                                                            "--memory-mib",
                                                            "--max-body-mib",
                                                            "--max-images",
                                                            "--max-image-size",
                                                            "--request-timeout-s"},
                                                           {});
    capgrasp::server::ServerOptions options;
    const std::string db = flags.Required("--db");
    if (auto v = flags.Get("--host")) options.host = *v;
    if (auto v = flags.Get("--port")) options.port = capgrasp::IntArg(*v, "--port", 0, 65535);
    if (auto v = flags.Get("--threads"))
      options.threads = capgrasp::IntArg(*v, "--threads", 1, 1024);
    if (auto v = flags.Get("--plan-threads"))
      options.plan_threads = capgrasp::IntArg(*v, "--plan-threads", 1, 1024);
    if (auto v = flags.Get("--token-file")) options.token = ReadToken(*v);
    const int memory_mib =
        flags.Get("--memory-mib")
            ? capgrasp::IntArg(*flags.Get("--memory-mib"), "--memory-mib", 1, 1 << 20)
            : 1024;
    if (auto v = flags.Get("--max-body-mib"))
      options.limits.max_body_bytes = std::size_t(capgrasp::IntArg(*v, "--max-body-mib", 1, 4096))
                                      << 20;
    if (auto v = flags.Get("--max-images"))
      options.limits.max_images = capgrasp::IntArg(*v, "--max-images", 1, 4096);
    if (auto v = flags.Get("--max-image-size")) {
      const auto wh = capgrasp::SplitString(*v, 'x');
      if (wh.size() != 2) throw capgrasp::UsageError{"--max-image-size: expected WxH, got " + *v};
      options.limits.max_image_width = capgrasp::IntArg(wh[0], "--max-image-size", 2, 16384);
      options.limits.max_image_height = capgrasp::IntArg(wh[1], "--max-image-size", 2, 16384);
    }
    if (auto v = flags.Get("--request-timeout-s")) {
      char* end = nullptr;
      const double s = std::strtod(v->c_str(), &end);
      if (*end != '\0' || !(s > 0) || s > 3600)
        throw capgrasp::UsageError{"--request-timeout-s: expected seconds in (0, 3600], got " + *v};
      options.limits.request_timeout_s = s;
    }
    // OpenCV's own decoders refuse images above this many pixels (TIFF bombs); read once.
    const std::string pixels = std::to_string(std::size_t(options.limits.max_image_width) *
                                              std::size_t(options.limits.max_image_height));
    setenv("OPENCV_IO_MAX_IMAGE_PIXELS", pixels.c_str(), 1);

    // Signals go to one thread that stops the server (the others never see them).
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGUSR1);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    signal(SIGPIPE, SIG_IGN);

    const auto t0 = std::chrono::steady_clock::now();
    const capgrasp::plan::GraspRelease release(capgrasp::plan::OpenReleaseFile(db));
    capgrasp::plan::ModelCache cache(release, std::size_t(memory_mib) << 20);
    capgrasp::server::HttpServer server(release, cache, options);
    const int port = server.Bind();
    std::cout << "capgrasp-serve: release " << release.summary().release_id << " ("
              << release.models().size() << " models), listening on http://" << options.host << ":"
              << port << std::endl;

    std::atomic<bool> stopping{false};
    std::thread signal_thread([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      stopping = true;
      if (sig == SIGUSR1) return;  // Listen ended on its own
      std::cout << "capgrasp-serve: signal " << sig << ", draining" << std::endl;
      server.Stop();
    });
    // Models are prepared in the background; /v1/ready says when.
    std::thread prewarm([&] {
      try {
        const std::size_t n = cache.Prewarm(&stopping);
        const auto s = cache.Stats();
        std::cout << "capgrasp-serve: ready: " << n << " models prepared ("
                  << (s.resident_bytes >> 20) << " MiB, "
                  << std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()
                  << " s since start)" << std::endl;
      } catch (const std::exception& e) {
        std::cerr << "capgrasp-serve: preparing models: " << e.what() << std::endl;
      }
      server.SetReady(true);
    });
    server.Listen();
    prewarm.join();
    // Listen returns after Stop (the signal thread); otherwise wake that thread.
    if (!stopping) pthread_kill(signal_thread.native_handle(), SIGUSR1);
    signal_thread.join();
    std::cout << "capgrasp-serve: stopped" << std::endl;
    return 0;
  } catch (const capgrasp::UsageError& e) {
    std::cerr << "capgrasp-serve: " << e.message << "\n" << kUsage;
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-serve: " << e.what() << "\n";
    return 1;
  }
}
