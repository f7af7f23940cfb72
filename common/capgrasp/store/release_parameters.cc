#include "capgrasp/store/release_parameters.h"

#include <nlohmann/json.hpp>

#include "capgrasp/util/error.h"
#include "capgrasp/util/json_fields.h"

namespace capgrasp::store {

std::string ReleaseParameters::ToJson() const {
  // Key order is part of the format: a resumed build compares the text.
  nlohmann::ordered_json j;
  j["scales"] = scales;
  j["view_resolution"] = view_resolution;
  j["views"] = views;
  j["toy_reference_radius_m"] = toy_reference_radius_m;
  j["distance_factor"] = distance_factor;
  j["directory_units"] = LengthUnitName(directory_units);
  j["classes"] = classes
                     ? nlohmann::ordered_json{{"path", classes->path}, {"sha256", classes->sha256}}
                     : nlohmann::ordered_json(nullptr);
  j["framing"] = FramingName(framing);
  j["view_rotation_seed"] =
      view_rotation_seed ? nlohmann::json(*view_rotation_seed) : nlohmann::json(nullptr);
  if (db_views != "clean") j["db_views"] = db_views;
  j["canonical"] = nlohmann::ordered_json::parse(canonical.ToJson());
  j["sift"] = nlohmann::json::parse(sift.ToJson());
  j["codebook"] = nlohmann::json::parse(codebook.ToJson());
  j["grasps"] = {{"hand", grasps.hand},
                 {"mu", grasps.mu},
                 {"grasps_per_instance", grasps.grasps_per_instance},
                 {"seed", grasps.seed},
                 {"trials", grasps.trials}};
  if (grasps.enough_candidates > 0) j["grasps"]["enough_candidates"] = grasps.enough_candidates;
  j["neighbours"] = {{"count", neighbours.count},
                     {"omega_sr", neighbours.omega_sr},
                     {"distance", neighbours.distance},
                     {"alignment", neighbours.alignment}};
  j["crosstests"] = {{"neighbours", crosstests.neighbours},
                     {"transfer", crosstests.transfer},
                     {"backoff_m", crosstests.backoff_m},
                     {"max_travel_m", crosstests.max_travel_m},
                     {"approach_gap_m", crosstests.approach_gap_m}};
  if (crosstests.analysis != "static") j["crosstests"]["analysis"] = crosstests.analysis;
  if (priors != PriorParameters{})
    j["priors"] = {{"omegas", priors.omegas}, {"centres", priors.centres}, {"top_k", priors.top_k}};
  return j.dump();
}

ReleaseParameters ReleaseParameters::FromJson(const std::string& text) {
  const std::string where = "release parameters";
  const nlohmann::json j = ParseJsonObject(text, where);
  JsonFields f(j, where);
  ReleaseParameters p;
  const nlohmann::json& scales = f.Raw("scales");
  if (!scales.is_array() || scales.empty()) ThrowInvalid(f.Path("scales") + ": expected a list");
  p.scales.clear();
  for (const auto& s : scales) {
    if (!s.is_number() || !(s.get<double>() > 0))
      ThrowInvalid(f.Path("scales") + ": " + s.dump() + " is not a positive number");
    p.scales.push_back(s.get<double>());
  }
  p.view_resolution = f.Get<int>("view_resolution");
  p.views = f.Get<int>("views");
  if (p.views != kNumViews)
    ThrowInvalid(f.Path("views") + ": " + std::to_string(p.views) + " views per model, this " +
                 "build reads " + std::to_string(kNumViews));
  p.toy_reference_radius_m = f.Get<double>("toy_reference_radius_m");
  p.distance_factor = f.Get<double>("distance_factor");
  p.directory_units = ParseLengthUnit(f.Get<std::string>("directory_units"));
  if (const nlohmann::json& c = f.Raw("classes"); !c.is_null()) {
    JsonFields cf(c, f.Path("classes"));
    p.classes = ClassesFile{cf.Get<std::string>("path"), cf.Get<std::string>("sha256")};
    cf.Done();
  }
  p.framing = ParseFraming(f.Get<std::string>("framing"));
  if (const nlohmann::json& seed = f.Raw("view_rotation_seed"); !seed.is_null())
    p.view_rotation_seed = f.Get<std::uint64_t>("view_rotation_seed");
  if (f.Has("db_views")) {
    p.db_views = f.Get<std::string>("db_views");
    if (p.db_views != "clean" && p.db_views != "sensor" && p.db_views != "both")
      ThrowInvalid(f.Path("db_views") + ": '" + p.db_views + "' is not clean, sensor or both");
  }
  p.canonical = CanonicalViewOptions::FromJson(f.Raw("canonical").dump(), f.Path("canonical"));
  p.sift = SiftOptions::FromJson(f.Raw("sift").dump(), f.Path("sift"));
  p.codebook = CodebookOptions::FromJson(f.Raw("codebook").dump(), f.Path("codebook"));
  JsonFields g(f.Raw("grasps"), f.Path("grasps"));
  p.grasps.hand = g.Get<std::string>("hand");
  p.grasps.mu = g.Get<double>("mu");
  p.grasps.grasps_per_instance = g.Get<int>("grasps_per_instance");
  p.grasps.seed = g.Get<std::uint64_t>("seed");
  p.grasps.trials = g.Get<int>("trials");
  if (g.Has("enough_candidates")) p.grasps.enough_candidates = g.Get<int>("enough_candidates");
  g.Done();
  JsonFields n(f.Raw("neighbours"), f.Path("neighbours"));
  p.neighbours.count = n.Get<int>("count");
  p.neighbours.omega_sr = n.Get<double>("omega_sr");
  p.neighbours.distance = n.Get<std::string>("distance");
  if (p.neighbours.distance != "paper" && p.neighbours.distance != "idf")
    ThrowInvalid(n.Path("distance") + ": '" + p.neighbours.distance + "' is not paper or idf");
  p.neighbours.alignment = n.Get<std::string>("alignment");
  n.Done();
  JsonFields c(f.Raw("crosstests"), f.Path("crosstests"));
  p.crosstests.neighbours = c.Get<int>("neighbours");
  p.crosstests.transfer = c.Get<std::string>("transfer");
  p.crosstests.backoff_m = c.Get<double>("backoff_m");
  p.crosstests.max_travel_m = c.Get<double>("max_travel_m");
  p.crosstests.approach_gap_m = c.Get<double>("approach_gap_m");
  if (c.Has("analysis")) {
    p.crosstests.analysis = c.Get<std::string>("analysis");
    if (p.crosstests.analysis != "static" && p.crosstests.analysis != "dynamic")
      ThrowInvalid(c.Path("analysis") + ": '" + p.crosstests.analysis +
                   "' is not static or dynamic");
  }
  c.Done();
  if (f.Has("priors")) {
    JsonFields r(f.Raw("priors"), f.Path("priors"));
    const nlohmann::json& omegas = r.Raw("omegas");
    if (!omegas.is_array() || omegas.empty())
      ThrowInvalid(r.Path("omegas") + ": expected a list of solid angle names");
    p.priors.omegas.clear();
    for (const auto& o : omegas) {
      if (!o.is_string()) ThrowInvalid(r.Path("omegas") + ": " + o.dump() + " is not a name");
      ParseSolidAngle(o.get<std::string>());  // throws naming the text
      p.priors.omegas.push_back(o.get<std::string>());
    }
    p.priors.centres = r.Get<int>("centres");
    p.priors.top_k = r.Get<int>("top_k");
    r.Done();
  }
  f.Done();
  return p;
}

QueryCapOptions ReleaseParameters::QueryOptions() const {
  QueryCapOptions o;
  o.framing = framing;
  o.canonical = canonical;
  o.sphere_distance_factor = distance_factor;
  o.sift = sift;
  return o;
}

bool ReleaseParameters::operator==(const ReleaseParameters& other) const {
  // The JSON holds every field that is recorded (CodebookOptions::jobs is not).
  return ToJson() == other.ToJson();
}

}  // namespace capgrasp::store
