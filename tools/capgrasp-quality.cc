// capgrasp-quality: Ferrari-Canny L1 epsilon and hull volume of one grasp given as JSON.
//
//   capgrasp-quality [FILE | -]      reads FILE (or stdin) and prints one JSON line
//   capgrasp-quality --help
//
// Exit status: 0 on success, 2 for bad input (the message on stderr names the field),
// 1 for any other failure.
#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "capgrasp/grasp/wrench_space.h"
#include "capgrasp/util/error.h"

namespace {

constexpr const char* kUsage = R"(usage: capgrasp-quality [FILE | -]
       capgrasp-quality --help

Reads one grasp as JSON from FILE (or standard input when FILE is absent or "-") and prints
its Ferrari-Canny L1 quality as one JSON line:

  input   {"mu": 0.5,                      friction coefficient, >= 0
           "center_of_mass": [x, y, z],    object centre of mass (same length unit as points)
           "torque_radius": r,             rho > 0, e.g. largest distance from the centre of
                                           mass to the mesh (makes epsilon scale-free)
           "contacts": [{"point": [x, y, z], "normal": [x, y, z]}, ...],
                                           normals point into the object (any non-zero length)
           "friction_edges": 8}            optional, edges per friction cone, integer >= 3

  output  {"state": "closed" | "not_closed" | "degenerate" | "no_contacts",
           "epsilon": e, "volume": v}

Definitions: shared/reference/grasp-quality.md. Exit status 0 on success, 2 for bad input
(stderr names the offending field), 1 for other failures.
)";

// Bad input: the message names the field.
struct InputError {
  std::string message;
};

double Number(const nlohmann::json& value, const std::string& field) {
  if (!value.is_number()) throw InputError{field + ": expected a number, got " + value.dump()};
  const double x = value.get<double>();
  if (!std::isfinite(x)) throw InputError{field + ": must be finite, got " + value.dump()};
  return x;
}

Eigen::Vector3d Vector3(const nlohmann::json& value, const std::string& field) {
  if (!value.is_array() || value.size() != 3)
    throw InputError{field + ": expected an array of 3 numbers, got " + value.dump()};
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) v(i) = Number(value[i], field + "[" + std::to_string(i) + "]");
  return v;
}

const nlohmann::json& Required(const nlohmann::json& object,
                               const std::string& key,
                               const std::string& where) {
  auto it = object.find(key);
  if (it == object.end()) throw InputError{where + key + ": missing field"};
  return *it;
}

void RejectUnknown(const nlohmann::json& object,
                   const std::set<std::string>& known,
                   const std::string& where) {
  for (auto it = object.begin(); it != object.end(); ++it)
    if (!known.count(it.key())) throw InputError{where + it.key() + ": unknown field"};
}

struct Request {
  std::vector<capgrasp::GraspContact> contacts;
  Eigen::Vector3d center_of_mass;
  double torque_radius = 0.0;
  capgrasp::WrenchSpaceOptions options;
};

Request ParseRequest(const std::string& text) {
  nlohmann::json root;
  std::string last_key;  // the field being read when the parser failed (e.g. number overflow)
  try {
    root = nlohmann::json::parse(
        text, [&](int /*depth*/, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
          if (event == nlohmann::json::parse_event_t::key) last_key = parsed.get<std::string>();
          return true;
        });
  } catch (const nlohmann::json::exception& e) {
    throw InputError{"malformed JSON" +
                     (last_key.empty() ? std::string() : " in field '" + last_key + "'") + ": " +
                     e.what()};
  }
  if (!root.is_object()) throw InputError{"malformed JSON: the top level must be an object"};
  RejectUnknown(root, {"mu", "center_of_mass", "torque_radius", "contacts", "friction_edges"}, "");

  Request request;
  request.options.mu = Number(Required(root, "mu", ""), "mu");
  if (request.options.mu < 0.0) throw InputError{"mu: must be >= 0, got " + root["mu"].dump()};
  request.center_of_mass = Vector3(Required(root, "center_of_mass", ""), "center_of_mass");
  request.torque_radius = Number(Required(root, "torque_radius", ""), "torque_radius");
  if (request.torque_radius <= 0.0)
    throw InputError{"torque_radius: must be > 0, got " + root["torque_radius"].dump()};
  if (auto it = root.find("friction_edges"); it != root.end()) {
    if (!it->is_number_integer() || it->get<long long>() < 3 || it->get<long long>() > 4096)
      throw InputError{"friction_edges: expected an integer in [3, 4096], got " + it->dump()};
    request.options.friction_edges = it->get<int>();
  }
  const auto& contacts = Required(root, "contacts", "");
  if (!contacts.is_array())
    throw InputError{"contacts: expected an array of {\"point\", \"normal\"} objects, got " +
                     contacts.dump()};
  for (std::size_t i = 0; i < contacts.size(); ++i) {
    const std::string where = "contacts[" + std::to_string(i) + "].";
    const auto& c = contacts[i];
    if (!c.is_object())
      throw InputError{"contacts[" + std::to_string(i) + "]: expected an object, got " + c.dump()};
    RejectUnknown(c, {"point", "normal"}, where);
    capgrasp::GraspContact contact;
    contact.point = Vector3(Required(c, "point", where), where + "point");
    contact.normal = Vector3(Required(c, "normal", where), where + "normal");
    if (!(contact.normal.norm() > 1e-12))
      throw InputError{where + "normal: must be non-zero, got " + c["normal"].dump()};
    request.contacts.push_back(contact);
  }
  return request;
}

std::string ReadAll(std::istream& in) {
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace

int main(int argc, char** argv) {
  std::string path = "-";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      std::cout << kUsage;
      return 0;
    }
    if (arg.size() > 1 && arg[0] == '-') {
      std::cerr << "capgrasp-quality: unknown option '" << arg << "' (see --help)\n";
      return 2;
    }
    if (path != "-") {
      std::cerr << "capgrasp-quality: more than one input file (see --help)\n";
      return 2;
    }
    path = arg;
  }
  const std::string source = path == "-" ? std::string("<stdin>") : path;
  try {
    std::string text;
    if (path == "-") {
      text = ReadAll(std::cin);
    } else {
      std::ifstream in(path, std::ios::binary);
      if (!in) {
        std::cerr << "capgrasp-quality: " << source << ": cannot open file\n";
        return 2;
      }
      text = ReadAll(in);
    }
    const Request request = ParseRequest(text);
    const capgrasp::GraspQuality q = capgrasp::EvaluateGrasp(
        request.contacts, request.center_of_mass, request.torque_radius, request.options);
    nlohmann::ordered_json out;
    out["state"] = std::string(capgrasp::ClosureStateName(q.state));
    out["epsilon"] = q.epsilon;
    out["volume"] = q.volume;
    std::cout << out.dump() << "\n";
    return 0;
  } catch (const InputError& e) {
    std::cerr << "capgrasp-quality: " << source << ": " << e.message << "\n";
    return 2;
  } catch (const capgrasp::Error& e) {
    std::cerr << "capgrasp-quality: " << source << ": " << capgrasp::ErrorKindName(e.kind()) << ": "
              << e.what() << "\n";
    return e.kind() == capgrasp::ErrorKind::kInvalidInput ? 2 : 1;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-quality: " << source << ": " << e.what() << "\n";
    return 1;
  }
}
