// The query server's HTTP layer (cpp-httplib): the routes of openapi.h over the pipeline
// (plan/pipeline.h), request parsing (serve/request.h) and problem documents (serve/problem.h),
// and the web viewer: its page and scripts (viewer_files.h) and the data it reads
// (serve/viewer_data.h).
// Requests run on a fixed thread pool; the release is only read, so one request never affects
// another. Stop() (from a signal thread) stops accepting, lets in-flight requests finish, and
// makes Listen() return. httplib.h stays inside http_server.cc (its <resolv.h> `_res` macro
// breaks Eigen included after it).
#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "capgrasp/plan/grasp_release.h"
#include "capgrasp/serve/request.h"

namespace capgrasp::server {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;  // 0: any free port (Bind returns it)
  int threads = 0;  // request threads; 0: the hardware's
  // Participants in one request's parallel work (alignments, live cross-tests, scan checks),
  // a pool shared by all requests; 0: the hardware's, 1: each request on its own thread.
  int plan_threads = 0;
  std::string token;  // bearer token; empty: none asked
  serve::Limits limits;
};

class HttpServer {
 public:
  HttpServer(const plan::GraspRelease& release, plan::ModelCache& cache, ServerOptions options);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds the socket; returns the port. Throws Error(kIo) when it cannot.
  int Bind();
  // Serves until Stop(); returns after the in-flight requests are answered.
  void Listen();
  void Stop();
  // GET /v1/ready answers 200 once set.
  void SetReady(bool ready);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace capgrasp::server
