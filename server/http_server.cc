#include "http_server.h"

#include <chrono>
#include <iostream>
#include <regex>
#include <set>
#include <sstream>
#include <thread>

#include "capgrasp/serve/gltf.h"
#include "capgrasp/serve/problem.h"
#include "capgrasp/serve/response.h"
#include "capgrasp/serve/viewer_data.h"
#include "metrics.h"
#include "openapi.h"
#include "viewer_files.h"

// clang-format off
#include <httplib.h>  // last: its <resolv.h> defines _res, which breaks Eigen after it
// clang-format on

namespace capgrasp::server {
namespace {

using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;

thread_local Clock::time_point t_request_start;

// cpp-httplib compresses "application/json" and "text/*" bodies itself, with brotli when the
// client accepts it (every browser does) at a quality that takes seconds for a megabyte on a
// loaded core. Answers are sent as they are (the charset parameter keeps httplib from
// compressing); a body of a few hundred kB costs nothing on a local network.
constexpr const char* kJsonType = "application/json; charset=utf-8";

// Bytes that are not UTF-8 (a request's text echoed in an answer, a parser's message quoting
// the bad input) are written as U+FFFD: serialising never throws, so bad input stays a 4xx.
std::string Dump(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

void SendJson(httplib::Response& res, int status, const Json& body) {
  res.status = status;
  res.set_content(Dump(body), kJsonType);
}

void SendProblem(httplib::Response& res, const serve::Problem& p) {
  if (!p.log.empty()) std::cerr << "capgrasp-serve: " << p.status << ": " << p.log << "\n";
  res.status = p.status;
  res.set_content(Dump(p.ToJson()), serve::kProblemContentType);
}

bool ConstantTimeEqual(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

// A query parameter as an integer in [lo, hi] (400 naming it otherwise).
int QueryInt(const httplib::Request& req, const std::string& name, int fallback, int lo, int hi) {
  if (!req.has_param(name.c_str())) return fallback;
  const std::string text = req.get_param_value(name.c_str());
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno != 0 || v < lo || v > hi)
    throw serve::RequestError(
        serve::ProblemClass::kMalformed,
        name,
        "'" + text + "': expected an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(v);
}

// A comma-separated query parameter of names from `allowed` (400 naming it otherwise).
std::set<std::string> QueryNames(const httplib::Request& req,
                                 const std::string& name,
                                 const std::set<std::string>& allowed) {
  std::set<std::string> out;
  if (!req.has_param(name.c_str())) return out;
  std::string item;
  std::stringstream text(req.get_param_value(name.c_str()));
  while (std::getline(text, item, ',')) {
    if (!allowed.count(item)) {
      std::string list;
      for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
      throw serve::RequestError(
          serve::ProblemClass::kMalformed, name, "'" + item + "': expected some of " + list);
    }
    out.insert(item);
  }
  return out;
}

void SendFile(httplib::Response& res, const StaticFile& file) {
  res.status = 200;
  res.set_content(std::string(file.bytes), std::string(file.content_type));
  // Compiled into this binary: unchanged for as long as it runs.
  res.set_header("Cache-Control", "no-cache");
}

std::string Lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

struct HttpServer::Impl {
  const plan::GraspRelease& release;
  plan::ModelCache& cache;
  ServerOptions options;
  httplib::Server http;
  Metrics metrics;
  ThreadPool plan_pool;
  std::atomic<bool> ready{false};
  struct Compiled {
    const Route* route;
    std::regex pattern;
  };
  std::vector<Compiled> routes;

  Impl(const plan::GraspRelease& r, plan::ModelCache& c, ServerOptions o)
      : release(r), cache(c), options(std::move(o)), plan_pool(options.plan_threads) {}

  const Route* Match(const std::string& path,
                     const std::string& method,
                     bool* path_known,
                     std::string* allow) const {
    *path_known = false;
    const Route* hit = nullptr;
    for (const Compiled& c : routes)
      if (std::regex_match(path, c.pattern)) {
        *path_known = true;
        if (!allow->empty()) *allow += ", ";
        *allow += c.route->method;
        if (c.route->method == method || (method == "HEAD" && c.route->method == "GET"))
          hit = c.route;
      }
    return hit;
  }

  // Everything that is decided before the body is read: the route, the method, the token,
  // the content encoding.
  httplib::Server::HandlerResponse PreRoute(const httplib::Request& req, httplib::Response& res) {
    t_request_start = Clock::now();
    bool known = false;
    std::string allow;
    const Route* route = Match(req.path, req.method, &known, &allow);
    if (!known) {
      SendProblem(res, serve::HttpProblem(404, "no route " + req.path));
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!route) {
      res.set_header("Allow", allow);
      SendProblem(
          res,
          serve::HttpProblem(
              405, req.method + " is not allowed on " + req.path + " (allowed: " + allow + ")"));
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!route->public_route && !options.token.empty()) {
      const std::string auth = req.get_header_value("Authorization");
      if (auth.rfind("Bearer ", 0) != 0 || !ConstantTimeEqual(auth.substr(7), options.token)) {
        res.set_header("WWW-Authenticate", "Bearer");
        SendProblem(res,
                    serve::HttpProblem(
                        401, "this route needs 'Authorization: Bearer <token>'", "Authorization"));
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    const std::string encoding = req.get_header_value("Content-Encoding");
    if (!encoding.empty() && encoding != "identity") {
      // A compressed body could expand past the body limit after it was checked.
      SendProblem(res,
                  serve::HttpProblem(415,
                                     "Content-Encoding '" + encoding +
                                         "' is not accepted: send the body uncompressed",
                                     "Content-Encoding"));
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  void GraspPlan(const httplib::Request& req, httplib::Response& res) {
    serve::PlanRequest request;
    const std::string type = req.get_header_value("Content-Type");
    if (req.is_multipart_form_data()) {
      std::map<std::string, serve::Part> parts;
      for (const auto& [name, part] : req.files) {
        if (parts.count(name))
          throw serve::RequestError(
              serve::ProblemClass::kMalformed, name, "two body parts named '" + name + "'");
        parts[name] = serve::Part{part.content_type, part.content};
      }
      request = serve::ParseMultipartRequest(parts, options.limits);
    } else if (type.rfind("application/json", 0) == 0) {
      request = serve::ParseJsonRequest(req.body, options.limits);
    } else {
      SendProblem(res,
                  serve::HttpProblem(
                      415,
                      "Content-Type '" + type + "': send multipart/form-data or application/json",
                      "Content-Type"));
      return;
    }
    if (!request.hand.empty() && request.hand != release.summary().hand &&
        request.hand != release.hand().name())
      throw serve::RequestError(
          serve::ProblemClass::kUnprocessable,
          "hand",
          "'" + request.hand + "': this release's grasps are for '" + release.hand().name() + "'");
    if (request.options.exclude_model_id && !release.FindModel(*request.options.exclude_model_id))
      throw serve::RequestError(
          serve::ProblemClass::kUnprocessable,
          "exclude_model_id",
          "model " + std::to_string(*request.options.exclude_model_id) + " is not in the release");
    request.options.deadline =
        t_request_start + std::chrono::duration_cast<Clock::duration>(
                              std::chrono::duration<double>(options.limits.request_timeout_s));
    const plan::PlanResult result = plan::QueryGrasps(release,
                                                      cache,
                                                      request.images,
                                                      request.options,
                                                      plan_pool.size() > 1 ? &plan_pool : nullptr);
    metrics.ObserveStages(result.times);
    Json answer = serve::PlanResultJson(result, release, request.frame_id);
    if (request.include.any())
      serve::AddPlanDetail(answer, result, release, cache, request.include);
    SendJson(res, 200, answer);
  }

  const plan::ModelInfo& ModelOf(const httplib::Request& req) const {
    const std::string id = req.matches[1];
    if (id.size() > 18) throw std::out_of_range("model " + id);
    const plan::ModelInfo* m = release.FindModel(std::stoll(id));
    if (!m) throw std::out_of_range("model " + id);
    return *m;
  }

  int ViewOf(const httplib::Request& req) const {
    const std::string view = req.matches[2];
    if (view.size() > 4) throw std::out_of_range("view " + view);
    return std::stoi(view);
  }

  // The viewer's and the release browser's routes (viewer_files.h, serve/viewer_data.h);
  // false when `op` is not one of them.
  bool HandleViewer(const std::string& op, const httplib::Request& req, httplib::Response& res) {
    if (op == "getViewer") {
      SendFile(res, *FindViewerFile("index.html"));
    } else if (op == "getViewerFile") {
      const std::string name = req.matches[1];
      const auto file = FindViewerFile(name);
      if (file) {
        SendFile(res, *file);
      } else if (!ViewerHasThree() && name.rfind("three", 0) == 0) {
        SendProblem(res,
                    serve::HttpProblem(503,
                                       "three.js was not installed when this server was built "
                                       "(make deps runs npm ci in server/viewer)",
                                       "file"));
      } else {
        SendProblem(res, serve::HttpProblem(404, "no viewer file '" + name + "'", "file"));
      }
    } else if (op == "getHand") {
      SendJson(res, 200, serve::HandJson(release.hand()));
    } else if (op == "getHandLinks") {
      res.status = 200;
      res.set_content(serve::HandLinksGlb(release.hand()), serve::kGlbContentType);
    } else if (op == "getModelMesh") {
      res.status = 200;
      res.set_content(serve::ModelMeshGlb(release, ModelOf(req).model_id), serve::kGlbContentType);
    } else if (op == "listModelViews") {
      SendJson(res, 200, serve::ViewsJson(ModelOf(req)));
    } else if (op == "getModelView") {
      const plan::ModelInfo& m = ModelOf(req);
      res.status = 200;
      res.set_content(serve::ViewPng(release, m.model_id, ViewOf(req)), "image/png");
    } else if (op == "getContactSheet") {
      res.status = 200;
      res.set_content(serve::ContactSheetPng(release, ModelOf(req).model_id), "image/png");
    } else if (op == "getModelNeighbours") {
      const int limit = QueryInt(req, "limit", 10, 1, 100);
      SendJson(res, 200, serve::NeighboursJson(release, ModelOf(req).model_id, limit));
    } else if (op == "getDemoScan") {
      const plan::ModelInfo& m = ModelOf(req);
      serve::DemoScanOptions o;
      const std::string omega = req.has_param("omega") ? req.get_param_value("omega") : "pi";
      if (omega == "0")
        o.omega = SolidAngle::k0;
      else if (omega != "pi")
        throw serve::RequestError(
            serve::ProblemClass::kMalformed, "omega", "'" + omega + "': expected 0 or pi");
      o.seed = static_cast<std::uint64_t>(QueryInt(req, "seed", 1, 0, 1 << 30));
      const std::string noise = req.has_param("noise") ? req.get_param_value("noise") : "true";
      if (noise != "true" && noise != "false")
        throw serve::RequestError(
            serve::ProblemClass::kMalformed, "noise", "'" + noise + "': expected true or false");
      o.noise = noise == "true";
      SendJson(res, 200, serve::DemoScanJson(release, m.model_id, o));
    } else {
      return false;
    }
    return true;
  }

  void Handle(const std::string& op, const httplib::Request& req, httplib::Response& res) {
    if (HandleViewer(op, req, res)) return;
    if (op == "getHealth") {
      SendJson(res, 200, {{"status", "alive"}});
    } else if (op == "getReady") {
      const plan::ModelCacheStats s = cache.Stats();
      SendJson(res,
               ready ? 200 : 503,
               {{"ready", ready.load()},
                {"models", release.models().size()},
                {"prepared", s.resident_models}});
    } else if (op == "getRelease") {
      Json j = serve::ReleaseJson(release);
      const plan::ModelCacheStats s = cache.Stats();
      j["cache"] = {
          {"resident_models", s.resident_models},
          {"resident_bytes", s.resident_bytes},
          {"budget_bytes", s.budget_bytes},
          {"bytes_per_model", s.resident_models ? s.resident_bytes / s.resident_models : 0},
          {"cold_seconds_max", s.cold_seconds_max},
          {"cold_seconds_mean", s.misses ? s.cold_seconds_total / s.misses : 0.0}};
      SendJson(res, 200, j);
    } else if (op == "listModels") {
      const int offset = QueryInt(req, "offset", 0, 0, 1 << 30);
      const int limit = QueryInt(req, "limit", 100, 1, 1000);
      const std::string cls = req.has_param("class") ? req.get_param_value("class") : "";
      const std::string search =
          req.has_param("search") ? Lower(req.get_param_value("search")) : "";
      Json models = Json::array();
      int matched = 0;
      for (const plan::ModelInfo& m : release.models()) {
        if (!cls.empty() && m.class_name != cls) continue;
        if (!search.empty() && Lower(m.name).find(search) == std::string::npos) continue;
        if (matched >= offset && matched < offset + limit) models.push_back(serve::ModelJson(m));
        ++matched;
      }
      SendJson(
          res, 200, {{"total", matched}, {"offset", offset}, {"limit", limit}, {"models", models}});
    } else if (op == "getModel") {
      SendJson(res, 200, serve::ModelJson(ModelOf(req)));
    } else if (op == "getModelGrasps") {
      const plan::ModelInfo& m = ModelOf(req);
      const std::set<std::string> include = QueryNames(req, "include", {"hand", "contacts"});
      const auto prepared = cache.Get(m.model_id);
      Json grasps = Json::array();
      for (const plan::PreparedInstance& inst : prepared->instances)
        for (const store::StoredGrasp& g : inst.grasps) {
          Json j = serve::StoredGraspJson(g, inst.info, release.hand());
          serve::AddStoredGraspDetail(
              j, g, release.hand(), include.count("hand") > 0, include.count("contacts") > 0);
          grasps.push_back(std::move(j));
        }
      SendJson(res,
               200,
               {{"model_id", m.model_id}, {"hand", release.summary().hand}, {"grasps", grasps}});
    } else if (op == "createGraspPlan") {
      GraspPlan(req, res);
    } else if (op == "getMetrics") {
      res.status = 200;
      res.set_content(metrics.Text(cache.Stats()), "text/plain; version=0.0.4");
    } else if (op == "getOpenApi") {
      SendJson(res, 200, OpenApiDocument());
    } else {
      CAPGRASP_CHECK(false, "no handler for operation " + op);
    }
  }

  void Register() {
    for (const Route& r : Routes()) {
      routes.push_back({&r, std::regex(RoutePattern(r))});
      const std::string op = r.operation_id;
      auto handler = [this, op](const httplib::Request& req, httplib::Response& res) {
        try {
          Handle(op, req, res);
        } catch (const std::out_of_range& e) {
          SendProblem(
              res,
              serve::HttpProblem(404, std::string("no ") + e.what() + " in the release", "id"));
        } catch (const std::exception& e) {
          SendProblem(res, serve::ProblemFor(e));
        }
      };
      const std::string pattern = RoutePattern(r);
      if (r.method == "GET")
        http.Get(pattern, handler);
      else if (r.method == "POST")
        http.Post(pattern, handler);
      else
        CAPGRASP_CHECK(false, "route method " + r.method + " not supported");
    }
    http.set_pre_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) { return PreRoute(req, res); });
    // Statuses httplib sets itself (413 body too large, 400 unreadable multipart, ...) get a
    // problem document too.
    http.set_error_handler(
        httplib::Server::HandlerWithResponse([](const httplib::Request&, httplib::Response& res) {
          if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
          SendProblem(res,
                      serve::HttpProblem(res.status,
                                         res.status == 413 ? "the body is above the size limit"
                                                           : "the request could not be read"));
          return httplib::Server::HandlerResponse::Handled;
        }));
    http.set_exception_handler(
        [](const httplib::Request&, httplib::Response& res, std::exception_ptr ep) {
          try {
            std::rethrow_exception(ep);
          } catch (const std::exception& e) {
            SendProblem(res, serve::ProblemFor(e));
          } catch (...) {
            SendProblem(res, serve::HttpProblem(500, "unknown failure"));
          }
        });
    // Counted before the response is written (httplib's post-routing step, which every
    // response passes, errors included), so a client that reads /metrics right after its answer
    // sees its request counted; the logger runs only after the write.
    http.set_post_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
      bool known = false;
      std::string allow;
      const Route* r = Match(req.path, req.method, &known, &allow);
      const double s = std::chrono::duration<double>(Clock::now() - t_request_start).count();
      metrics.CountRequest(r ? r->path : "other", res.status, s);
    });
    http.set_payload_max_length(options.limits.max_body_bytes);
    // One request per connection: httplib holds a pool thread for as long as a kept-alive
    // connection is open (5 s idle by default), so a browser's six parallel connections to a
    // server of two threads stalled the viewer's page for seconds. A new loopback or LAN
    // connection costs well under a millisecond beside a plan's hundreds.
    http.set_keep_alive_max_count(1);
    const auto timeout = static_cast<time_t>(std::max(1.0, options.limits.request_timeout_s));
    http.set_read_timeout(timeout, 0);
    http.set_write_timeout(timeout, 0);
    const int threads = options.threads > 0
                            ? options.threads
                            : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
    http.new_task_queue = [threads] { return new httplib::ThreadPool(threads); };
  }
};

HttpServer::HttpServer(const plan::GraspRelease& release,
                       plan::ModelCache& cache,
                       ServerOptions options)
    : impl_(std::make_unique<Impl>(release, cache, std::move(options))) {
  impl_->options.limits.Validate();
  impl_->Register();
}

HttpServer::~HttpServer() = default;

int HttpServer::Bind() {
  const ServerOptions& o = impl_->options;
  if (o.port == 0) {
    const int port = impl_->http.bind_to_any_port(o.host);
    if (port <= 0) ThrowIo("cannot bind " + o.host + " on any port");
    return port;
  }
  if (!impl_->http.bind_to_port(o.host, o.port))
    ThrowIo("cannot bind " + o.host + ":" + std::to_string(o.port) + " (in use, or not permitted)");
  return o.port;
}

void HttpServer::Listen() { impl_->http.listen_after_bind(); }
void HttpServer::Stop() { impl_->http.stop(); }
void HttpServer::SetReady(bool ready) { impl_->ready = ready; }

}  // namespace capgrasp::server
