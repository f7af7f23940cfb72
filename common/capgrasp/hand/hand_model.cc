#include "capgrasp/hand/hand_model.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <set>
#include <sstream>

#include "capgrasp/util/error.h"

namespace capgrasp {

using Json = nlohmann::json;

namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::string_view kFormat = "capgrasp-hand/1";

struct UnitSuffix {
  std::string_view suffix;
  double to_si;
};
constexpr UnitSuffix kLengthUnits[] = {{"_m", 1.0}, {"_mm", 1e-3}};
constexpr UnitSuffix kAngleUnits[] = {{"_rad", 1.0}, {"_deg", kDeg}};
constexpr UnitSuffix kTorqueUnits[] = {{"_nm", 1.0}};
constexpr UnitSuffix kForceUnits[] = {{"_n", 1.0}};
constexpr UnitSuffix kMassUnits[] = {{"_kg", 1.0}};

std::string Suffixes(std::string_view base, std::span<const UnitSuffix> units) {
  std::string text;
  for (std::size_t i = 0; i < units.size(); ++i) {
    if (i) text += i + 1 == units.size() ? " or " : ", ";
    text += std::string(base) + std::string(units[i].suffix);
  }
  return text;
}

std::span<const UnitSuffix> ValueUnits(JointType type) {
  return type == JointType::kRevolute ? std::span<const UnitSuffix>(kAngleUnits)
                                      : std::span<const UnitSuffix>(kLengthUnits);
}

// Where a value came from, for error messages: "<source>: <path>: <problem>".
struct Context {
  std::string source;
  [[noreturn]] void Fail(const std::string& path, const std::string& problem) const {
    ThrowInvalid(source + ": " + (path.empty() ? std::string("(top level)") : path) + ": " +
                 problem);
  }
};

std::string Join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

double FiniteNumber(const Context& ctx, const Json& value, const std::string& path) {
  if (!value.is_number()) ctx.Fail(path, "expected a number, got " + value.dump());
  const double x = value.get<double>();
  if (!std::isfinite(x)) ctx.Fail(path, "must be finite, got " + value.dump());
  return x;
}

Eigen::Vector3d Vector3(const Context& ctx, const Json& value, const std::string& path) {
  if (!value.is_array() || value.size() != 3)
    ctx.Fail(path, "expected an array of 3 numbers, got " + value.dump());
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i)
    v(i) =
        FiniteNumber(ctx, value[static_cast<std::size_t>(i)], path + "[" + std::to_string(i) + "]");
  return v;
}

// A JSON object being read: remembers which keys were used so that Done() can reject unknown
// ones (typos such as "a_mn" must not silently become a default). Keys "description" and
// "_anything" are comments and always allowed.
class Object {
 public:
  Object(const Context& ctx, const Json& json, std::string path)
      : ctx_(ctx), json_(json), path_(std::move(path)) {
    if (!json_.is_object()) ctx_.Fail(path_, "expected an object, got " + Short(json_));
  }

  const std::string& path() const { return path_; }
  // Once the object's name is known, messages say e.g. "joints[2] (f1_distal).dh".
  void SetPath(std::string path) { path_ = std::move(path); }
  std::string Path(std::string_view key) const { return Join(path_, key); }
  [[noreturn]] void Fail(const std::string& problem) const { ctx_.Fail(path_, problem); }
  [[noreturn]] void Fail(std::string_view key, const std::string& problem) const {
    ctx_.Fail(Path(key), problem);
  }

  const Json* Find(std::string_view key) {
    auto it = json_.find(std::string(key));
    if (it == json_.end()) return nullptr;
    used_.insert(std::string(key));
    return &*it;
  }
  const Json& Require(std::string_view key) {
    if (const Json* v = Find(key)) return *v;
    Fail("missing field '" + std::string(key) + "'");
  }

  std::string String(std::string_view key) {
    const Json& v = Require(key);
    if (!v.is_string()) Fail(key, "expected a string, got " + Short(v));
    return v.get<std::string>();
  }
  std::optional<std::string> OptionalString(std::string_view key) {
    if (!Find(key)) return std::nullopt;
    return String(key);
  }
  double Number(std::string_view key) { return FiniteNumber(ctx_, Require(key), Path(key)); }
  std::optional<double> OptionalNumber(std::string_view key) {
    if (const Json* v = Find(key)) return FiniteNumber(ctx_, *v, Path(key));
    return std::nullopt;
  }
  bool Bool(std::string_view key, bool fallback) {
    const Json* v = Find(key);
    if (!v) return fallback;
    if (!v->is_boolean()) Fail(key, "expected true or false, got " + Short(*v));
    return v->get<bool>();
  }
  Eigen::Vector3d Vector(std::string_view key) { return Vector3(ctx_, Require(key), Path(key)); }
  const Json& Array(std::string_view key) {
    const Json& v = Require(key);
    if (!v.is_array()) Fail(key, "expected an array, got " + Short(v));
    return v;
  }

  // A quantity with its unit in the key: base + one of the suffixes (e.g. a_m or a_mm),
  // converted to SI. Both spellings at once is an error; absent gives nullopt.
  std::optional<double> OptionalQuantity(std::string_view base, std::span<const UnitSuffix> units) {
    std::optional<double> result;
    std::string found;
    for (const auto& u : units) {
      const std::string key = std::string(base) + std::string(u.suffix);
      if (const Json* v = Find(key)) {
        if (result) Fail("give only one of " + found + " and " + key);
        result = FiniteNumber(ctx_, *v, Path(key)) * u.to_si;
        found = key;
      }
    }
    if (!result && json_.contains(std::string(base)))
      Fail(base, "the unit is part of the name: use " + Suffixes(base, units));
    return result;
  }
  double Quantity(std::string_view base, std::span<const UnitSuffix> units) {
    if (auto v = OptionalQuantity(base, units)) return *v;
    Fail("missing " + Suffixes(base, units));
  }
  std::optional<Eigen::Vector3d> OptionalLengthVector(std::string_view base) {
    std::optional<Eigen::Vector3d> result;
    for (const auto& u : kLengthUnits) {
      const std::string key = std::string(base) + std::string(u.suffix);
      if (const Json* v = Find(key)) {
        if (result) Fail("give only one of " + Suffixes(base, kLengthUnits));
        result = Vector3(ctx_, *v, Path(key)) * u.to_si;
      }
    }
    if (!result && json_.contains(std::string(base)))
      Fail(base, "the unit is part of the name: use " + Suffixes(base, kLengthUnits));
    return result;
  }

  void Done() const {
    for (auto it = json_.begin(); it != json_.end(); ++it) {
      const std::string& key = it.key();
      if (used_.count(key) || key == "description" || (!key.empty() && key[0] == '_')) continue;
      Fail(key, "unknown field");
    }
  }

 private:
  static std::string Short(const Json& v) {
    std::string text = v.dump();
    if (text.size() > 60) text = text.substr(0, 57) + "...";
    return text;
  }

  const Context& ctx_;
  const Json& json_;
  std::string path_;
  std::set<std::string> used_;
};

Eigen::Vector3d UnitVector(const Context& ctx, const Eigen::Vector3d& v, const std::string& path) {
  const double n = v.norm();
  if (!(n > 1e-12)) ctx.Fail(path, "must be a non-zero vector");
  return v / n;
}

// {"translation_mm": [x, y, z], "rotations": [{"axis": "y" | [x, y, z], "angle_deg": a}, ...]}
// = T(translation) * R1 * R2 * ... (each rotation about the axes of the frame the previous
// ones produced).
Eigen::Isometry3d ParsePose(const Context& ctx, const Json& json, const std::string& path) {
  Object o(ctx, json, path);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  if (auto t = o.OptionalLengthVector("translation")) pose.translation() = *t;
  if (o.Find("rotations")) {
    const Json& list = o.Array("rotations");
    for (std::size_t i = 0; i < list.size(); ++i) {
      Object r(ctx, list[i], o.Path("rotations") + "[" + std::to_string(i) + "]");
      const Json& axis_json = r.Require("axis");
      Eigen::Vector3d axis;
      if (axis_json.is_string()) {
        const std::string name = axis_json.get<std::string>();
        if (name == "x")
          axis = Eigen::Vector3d::UnitX();
        else if (name == "y")
          axis = Eigen::Vector3d::UnitY();
        else if (name == "z")
          axis = Eigen::Vector3d::UnitZ();
        else
          r.Fail("axis", "expected \"x\", \"y\", \"z\" or [x, y, z], got \"" + name + "\"");
      } else {
        axis = UnitVector(ctx, Vector3(ctx, axis_json, r.Path("axis")), r.Path("axis"));
      }
      const double angle = r.Quantity("angle", kAngleUnits);
      pose.rotate(Eigen::AngleAxisd(angle, axis));
      r.Done();
    }
  }
  o.Done();
  return pose;
}

JointType ParseJointType(const Object& o, const std::string& text, std::string_view key) {
  if (text == "revolute") return JointType::kRevolute;
  if (text == "prismatic") return JointType::kPrismatic;
  o.Fail(key, "expected \"revolute\" or \"prismatic\", got \"" + text + "\"");
}

std::string Named(const std::string& list, std::size_t i, const std::string& name) {
  return list + "[" + std::to_string(i) + "]" + (name.empty() ? "" : " (" + name + ")");
}

}  // namespace

// Reads a whole description; member of capgrasp so HandModel can befriend it.
class HandParser {
 public:
  HandParser(std::string source, std::filesystem::path base_dir)
      : ctx_{std::move(source)}, base_dir_(std::move(base_dir)) {}

  HandModel Parse(std::string_view text) {
    Json root;
    try {
      root = Json::parse(text);
    } catch (const Json::exception& e) {
      ctx_.Fail("", std::string("malformed JSON: ") + e.what());
    }
    Object top(ctx_, root, "");
    const std::string format = top.String("format");
    if (format != kFormat)
      top.Fail("format", "expected \"" + std::string(kFormat) + "\", got \"" + format + "\"");
    model_.name_ = top.String("name");
    if (model_.name_.empty()) top.Fail("name", "must not be empty");
    ParseDofs(top);
    ParseLinks(top);
    ParseJoints(top);
    ParsePalm(top);
    ParseFriction(top);
    ParseBreakaways();
    if (top.Find("eigengrasps")) ParseEigengrasps(top);
    top.Done();
    Validate();
    return std::move(model_);
  }

 private:
  void ParseDofs(Object& top) {
    const Json& list = top.Array("dofs");
    if (list.empty()) top.Fail("dofs", "a hand needs at least one DOF");
    for (std::size_t i = 0; i < list.size(); ++i) {
      Object o(ctx_, list[i], "dofs[" + std::to_string(i) + "]");
      HandDof dof;
      dof.name = o.String("name");
      if (dof.name.empty()) o.Fail("name", "must not be empty");
      o.SetPath(Named("dofs", i, dof.name));
      if (model_.FindDof(dof.name) >= 0) o.Fail("name", "duplicate DOF name '" + dof.name + "'");
      dof.type = ParseJointType(o, o.String("type"), "type");
      const auto units = ValueUnits(dof.type);
      dof.min = o.Quantity("min", units);
      dof.max = o.Quantity("max", units);
      if (!(dof.min < dof.max))
        o.Fail("limits must satisfy min < max, got min " + std::to_string(dof.min) + ", max " +
               std::to_string(dof.max) + " (SI)");
      dof.max_effort = dof.type == JointType::kRevolute ? o.Quantity("max_torque", kTorqueUnits)
                                                        : o.Quantity("max_force", kForceUnits);
      if (dof.max_effort <= 0.0)
        o.Fail(dof.type == JointType::kRevolute ? "max_torque_nm" : "max_force_n", "must be > 0");
      dof.closes = o.Bool("closes", true);
      if (const Json* b = o.Find("breakaway")) breakaway_json_.emplace_back(model_.dofs_.size(), b);
      o.Done();
      model_.dofs_.push_back(std::move(dof));
    }
  }

  CollisionShape ParseShape(const Json& json, const std::string& path) {
    Object o(ctx_, json, path);
    CollisionShape shape;
    const std::string type = o.String("type");
    shape.name = o.OptionalString("name").value_or("");
    if (const Json* pose = o.Find("pose")) shape.pose = ParsePose(ctx_, *pose, o.Path("pose"));
    auto positive = [&](std::string_view base, double value, bool allow_zero) {
      if (value < 0.0 || (!allow_zero && value == 0.0))
        o.Fail(std::string(base) + "_*", allow_zero ? "must be >= 0" : "must be > 0");
      return value;
    };
    if (type == "box") {
      shape.kind = CollisionShape::Kind::kBox;
      auto size = o.OptionalLengthVector("size");
      if (!size) o.Fail("missing " + Suffixes("size", kLengthUnits));
      if (!(size->minCoeff() > 0.0)) o.Fail("size", "all three sides must be > 0");
      shape.size = *size;
    } else if (type == "capsule") {
      shape.kind = CollisionShape::Kind::kCapsule;
      shape.radius = positive("radius", o.Quantity("radius", kLengthUnits), false);
      shape.length = positive("length", o.Quantity("length", kLengthUnits), true);
    } else if (type == "sphere") {
      shape.kind = CollisionShape::Kind::kSphere;
      shape.radius = positive("radius", o.Quantity("radius", kLengthUnits), false);
    } else if (type == "mesh") {
      shape.kind = CollisionShape::Kind::kMesh;
      std::filesystem::path file = o.String("file");
      if (file.empty()) o.Fail("file", "must not be empty");
      if (file.is_relative()) file = base_dir_ / file;
      if (!std::filesystem::exists(file)) o.Fail("file", "no such file: " + file.string());
      shape.mesh_file = std::filesystem::absolute(file).lexically_normal();
      const std::string units = o.String("units");
      try {
        shape.mesh_units = ParseLengthUnit(units);
      } catch (const Error& e) {
        o.Fail("units", e.what());
      }
      if (!IsMetric(shape.mesh_units)) o.Fail("units", "a hand mesh needs a metric unit");
    } else {
      o.Fail("type", "expected \"box\", \"capsule\", \"sphere\" or \"mesh\", got \"" + type + "\"");
    }
    o.Done();
    return shape;
  }

  void ParseLinks(Object& top) {
    const Json& list = top.Array("links");
    for (std::size_t i = 0; i < list.size(); ++i) {
      Object o(ctx_, list[i], "links[" + std::to_string(i) + "]");
      HandLink link;
      link.name = o.String("name");
      if (link.name.empty()) o.Fail("name", "must not be empty");
      if (model_.FindLink(link.name) >= 0)
        o.Fail("name", "duplicate link name '" + link.name + "'");
      const std::string path = Named("links", i, link.name);
      o.SetPath(path);
      link.mass = o.Quantity("mass", kMassUnits);
      if (link.mass < 0.0) o.Fail("mass_kg", "must be >= 0");
      if (o.Find("collision")) {
        const Json& shapes = o.Array("collision");
        for (std::size_t s = 0; s < shapes.size(); ++s)
          link.collision.push_back(
              ParseShape(shapes[s], path + ".collision[" + std::to_string(s) + "]"));
      }
      link.fingertip = o.OptionalLengthVector("fingertip");
      o.Done();
      model_.links_.push_back(std::move(link));
    }
    if (model_.links_.empty()) top.Fail("links", "a hand needs at least one link (the palm)");
  }

  int LinkIndex(Object& o, std::string_view key) {
    const std::string name = o.String(key);
    const int index = model_.FindLink(name);
    if (index < 0) o.Fail(key, "no link named '" + name + "'");
    return index;
  }

  void ParseJoints(Object& top) {
    const Json& list = top.Array("joints");
    for (std::size_t i = 0; i < list.size(); ++i) {
      Object o(ctx_, list[i], "joints[" + std::to_string(i) + "]");
      HandJoint joint;
      joint.name = o.String("name");
      if (joint.name.empty()) o.Fail("name", "must not be empty");
      o.SetPath(Named("joints", i, joint.name));
      if (model_.FindJoint(joint.name) >= 0)
        o.Fail("name", "duplicate joint name '" + joint.name + "'");
      joint.type = ParseJointType(o, o.String("type"), "type");
      joint.parent = LinkIndex(o, "parent");
      joint.child = LinkIndex(o, "child");
      if (joint.child == joint.parent) o.Fail("child", "a joint cannot connect a link to itself");
      if (joint.child == palm_candidate_)
        o.Fail("child", "the palm (links[0]) is the root: it cannot be a joint's child");
      if (const Json* origin = o.Find("origin"))
        joint.origin = ParsePose(ctx_, *origin, o.Path("origin"));
      const Json* dh = o.Find("dh");
      const Json* axis = o.Find("axis");
      if ((dh != nullptr) == (axis != nullptr))
        o.Fail("give exactly one of 'dh' (Denavit-Hartenberg) and 'axis'");
      if (dh) {
        Object d(ctx_, *dh, o.Path("dh"));
        DhParameters params;
        params.theta = d.Quantity("theta", kAngleUnits);
        params.d = d.Quantity("d", kLengthUnits);
        params.a = d.Quantity("a", kLengthUnits);
        params.alpha = d.Quantity("alpha", kAngleUnits);
        d.Done();
        joint.dh = params;
      } else {
        joint.axis = UnitVector(ctx_, Vector3(ctx_, *axis, o.Path("axis")), o.Path("axis"));
      }
      {
        Object c(ctx_, o.Require("coupling"), o.Path("coupling"));
        const Json& dof = c.Require("dof");
        if (dof.is_string()) {
          joint.dof = model_.FindDof(dof.get<std::string>());
          if (joint.dof < 0) c.Fail("dof", "no DOF named '" + dof.get<std::string>() + "'");
        } else if (dof.is_number_integer()) {
          const long long index = dof.get<long long>();
          if (index < 0 || index >= model_.num_dofs())
            c.Fail("dof",
                   "index " + std::to_string(index) + " out of range [0, " +
                       std::to_string(model_.num_dofs()) + ")");
          joint.dof = static_cast<int>(index);
        } else {
          c.Fail("dof", "expected a DOF name or index, got " + dof.dump());
        }
        if (model_.dofs_[static_cast<std::size_t>(joint.dof)].type != joint.type)
          c.Fail("dof",
                 "a " + std::string(JointTypeName(joint.type)) + " joint cannot follow the " +
                     std::string(JointTypeName(model_.dofs_[joint.dof].type)) + " DOF '" +
                     model_.dofs_[joint.dof].name + "'");
        joint.ratio = c.OptionalNumber("ratio").value_or(1.0);
        if (joint.ratio == 0.0) c.Fail("ratio", "must be non-zero");
        joint.offset = c.OptionalQuantity("offset", ValueUnits(joint.type)).value_or(0.0);
        c.Done();
      }
      if (const Json* limits = o.Find("limits")) {
        Object l(ctx_, *limits, o.Path("limits"));
        joint.min = l.Quantity("min", ValueUnits(joint.type));
        joint.max = l.Quantity("max", ValueUnits(joint.type));
        if (!(joint.min < joint.max)) l.Fail("limits must satisfy min < max");
        l.Done();
      }
      o.Done();
      // Parents come first: the parent is the palm or the child of an earlier joint.
      if (joint.parent != palm_candidate_ && !HasParentJoint(joint.parent))
        o.Fail("parent",
               "link '" + model_.links_[joint.parent].name +
                   "' is not the palm and no earlier joint has it as its child "
                   "(list joints parents first)");
      if (HasParentJoint(joint.child))
        o.Fail(
            "child",
            "link '" + model_.links_[joint.child].name + "' is already the child of another joint");
      model_.joints_.push_back(std::move(joint));
    }
  }

  bool HasParentJoint(int link) const {
    for (const auto& j : model_.joints_)
      if (j.child == link) return true;
    return false;
  }

  void ParsePalm(Object& top) {
    Object o(ctx_, top.Require("palm"), "palm");
    model_.palm_ = LinkIndex(o, "link");
    if (model_.palm_ != palm_candidate_)
      o.Fail("link",
             "the palm must be links[0] (the root of the joint tree), got '" +
                 model_.links_[model_.palm_].name + "'");
    model_.approach_.point =
        o.OptionalLengthVector("approach_point").value_or(Eigen::Vector3d::Zero());
    model_.approach_.direction =
        UnitVector(ctx_, o.Vector("approach_direction"), o.Path("approach_direction"));
    o.Done();
  }

  void ParseFriction(Object& top) {
    Object o(ctx_, top.Require("friction"), "friction");
    model_.friction_.material = o.String("material");
    model_.friction_.mu = o.Number("mu");
    if (model_.friction_.mu < 0.0) o.Fail("mu", "must be >= 0");
    o.Done();
  }

  void ParseBreakaways() {
    for (const auto& [dof_index, json] : breakaway_json_) {
      HandDof& dof = model_.dofs_[dof_index];
      Object o(ctx_, *json, Named("dofs", dof_index, dof.name) + ".breakaway");
      Breakaway b;
      const Json& names = o.Array("joints");
      if (names.empty()) o.Fail("joints", "list at least one joint");
      for (std::size_t i = 0; i < names.size(); ++i) {
        const std::string path = o.Path("joints") + "[" + std::to_string(i) + "]";
        if (!names[i].is_string()) ctx_.Fail(path, "expected a joint name, got " + names[i].dump());
        const int j = model_.FindJoint(names[i].get<std::string>());
        if (j < 0) ctx_.Fail(path, "no joint named '" + names[i].get<std::string>() + "'");
        if (model_.joints_[j].dof != static_cast<int>(dof_index))
          ctx_.Fail(
              path,
              "joint '" + model_.joints_[j].name + "' is not coupled to DOF '" + dof.name + "'");
        b.joints.push_back(j);
      }
      int driven = 0;
      for (const auto& joint : model_.joints_) driven += joint.dof == static_cast<int>(dof_index);
      if (static_cast<int>(b.joints.size()) >= driven)
        o.Fail("joints", "must leave at least one of the DOF's joints out (those stop first)");
      b.torque = dof.type == JointType::kRevolute ? o.Quantity("torque", kTorqueUnits)
                                                  : o.Quantity("force", kForceUnits);
      if (b.torque < 0.0) o.Fail("the breakaway effort must be >= 0");
      o.Done();
      dof.breakaway = std::move(b);
    }
  }

  void ParseEigengrasps(Object& top) {
    Object o(ctx_, *top.Find("eigengrasps"), "eigengrasps");
    const int n = model_.num_dofs();
    auto vector = [&](const Json& json, const std::string& path) {
      if (!json.is_array() || static_cast<int>(json.size()) != n)
        ctx_.Fail(path, "expected an array of " + std::to_string(n) + " numbers (one per DOF)");
      Eigen::VectorXd v(n);
      for (int i = 0; i < n; ++i)
        v(i) = FiniteNumber(
            ctx_, json[static_cast<std::size_t>(i)], path + "[" + std::to_string(i) + "]");
      return v;
    };
    Eigengrasps e;
    e.origin = vector(o.Require("origin_si"), o.Path("origin_si"));
    for (int i = 0; i < n; ++i)
      if (e.origin(i) < model_.dofs_[i].min || e.origin(i) > model_.dofs_[i].max)
        ctx_.Fail(o.Path("origin_si") + "[" + std::to_string(i) + "]",
                  "outside the limits of DOF '" + model_.dofs_[i].name + "'");
    const Json& dirs = o.Array("directions");
    if (dirs.empty()) o.Fail("directions", "list at least one eigengrasp");
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const std::string path = o.Path("directions") + "[" + std::to_string(i) + "]";
      Eigen::VectorXd d = vector(dirs[i], path);
      if (!(d.norm() > 0.0)) ctx_.Fail(path, "must be non-zero");
      e.directions.push_back(std::move(d));
    }
    o.Done();
    model_.eigengrasps_ = std::move(e);
  }

  void Validate() {
    // Every link but the palm hangs from exactly one joint.
    for (std::size_t i = 0; i < model_.links_.size(); ++i)
      if (static_cast<int>(i) != model_.palm_ && !HasParentJoint(static_cast<int>(i)))
        ctx_.Fail(Named("links", i, model_.links_[i].name),
                  "not the child of any joint (only the palm may be a root)");
    for (std::size_t d = 0; d < model_.dofs_.size(); ++d) {
      bool drives = false;
      for (const auto& j : model_.joints_) drives |= j.dof == static_cast<int>(d);
      if (!drives) ctx_.Fail(Named("dofs", d, model_.dofs_[d].name), "drives no joint");
    }
    // Joint limits must admit every DOF value (couplings are linear: check the ends).
    for (std::size_t i = 0; i < model_.joints_.size(); ++i) {
      const auto& j = model_.joints_[i];
      const auto& dof = model_.dofs_[j.dof];
      for (double v : {dof.min, dof.max}) {
        const double q = j.ratio * v + j.offset;
        if (q < j.min - 1e-9 || q > j.max + 1e-9)
          ctx_.Fail(Named("joints", i, j.name) + ".limits",
                    "DOF '" + dof.name + "' at its limit " + std::to_string(v) +
                        " drives the joint to " + std::to_string(q) +
                        ", outside its limits (SI units)");
      }
    }
  }

  Context ctx_;
  std::filesystem::path base_dir_;
  HandModel model_;
  const int palm_candidate_ = 0;
  std::vector<std::pair<std::size_t, const Json*>> breakaway_json_;
};

std::string_view JointTypeName(JointType type) {
  return type == JointType::kRevolute ? "revolute" : "prismatic";
}

Eigen::AlignedBox3d CollisionShape::BoundsInLink() const {
  Eigen::AlignedBox3d box;
  switch (kind) {
    case Kind::kBox:
      for (int c = 0; c < 8; ++c) {
        const Eigen::Vector3d corner((c & 1 ? 0.5 : -0.5) * size.x(),
                                     (c & 2 ? 0.5 : -0.5) * size.y(),
                                     (c & 4 ? 0.5 : -0.5) * size.z());
        box.extend(pose * corner);
      }
      break;
    case Kind::kCapsule:
      for (double s : {-0.5, 0.5}) {
        const Eigen::Vector3d centre = pose * Eigen::Vector3d(0, 0, s * length);
        box.extend(centre + Eigen::Vector3d::Constant(radius));
        box.extend(centre - Eigen::Vector3d::Constant(radius));
      }
      break;
    case Kind::kSphere:
      box.extend(pose.translation() + Eigen::Vector3d::Constant(radius));
      box.extend(pose.translation() - Eigen::Vector3d::Constant(radius));
      break;
    case Kind::kMesh:
      break;
  }
  return box;
}

Eigen::Isometry3d HandJoint::Transform(double value) const {
  Eigen::Isometry3d t = origin;
  if (dh) {
    const bool revolute = type == JointType::kRevolute;
    t.rotate(Eigen::AngleAxisd(dh->theta + (revolute ? value : 0.0), Eigen::Vector3d::UnitZ()));
    t.translate(Eigen::Vector3d(dh->a, 0.0, dh->d + (revolute ? 0.0 : value)));
    // Tz(d) Tx(a) commute; Rx(alpha) last.
    t.rotate(Eigen::AngleAxisd(dh->alpha, Eigen::Vector3d::UnitX()));
  } else if (type == JointType::kRevolute) {
    t.rotate(Eigen::AngleAxisd(value, axis));
  } else {
    t.translate(value * axis);
  }
  return t;
}

HandModel HandModel::Parse(std::string_view json_text,
                           std::string_view source,
                           const std::filesystem::path& base_dir) {
  return HandParser(std::string(source), base_dir).Parse(json_text);
}

HandModel HandModel::Load(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) ThrowIo(file.string() + ": cannot open hand description");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) ThrowIo(file.string() + ": read error");
  return Parse(text.str(), file.string(), file.parent_path());
}

int HandModel::FindLink(std::string_view name) const {
  for (std::size_t i = 0; i < links_.size(); ++i)
    if (links_[i].name == name) return static_cast<int>(i);
  return -1;
}
int HandModel::FindJoint(std::string_view name) const {
  for (std::size_t i = 0; i < joints_.size(); ++i)
    if (joints_[i].name == name) return static_cast<int>(i);
  return -1;
}
int HandModel::FindDof(std::string_view name) const {
  for (std::size_t i = 0; i < dofs_.size(); ++i)
    if (dofs_[i].name == name) return static_cast<int>(i);
  return -1;
}

Eigen::VectorXd HandModel::DofMin() const {
  Eigen::VectorXd v(num_dofs());
  for (int i = 0; i < num_dofs(); ++i) v(i) = dofs_[i].min;
  return v;
}
Eigen::VectorXd HandModel::DofMax() const {
  Eigen::VectorXd v(num_dofs());
  for (int i = 0; i < num_dofs(); ++i) v(i) = dofs_[i].max;
  return v;
}

void HandModel::CheckDofs(const Eigen::VectorXd& dofs, double tolerance) const {
  if (dofs.size() != num_dofs())
    ThrowInvalid("hand '" + name_ + "': expected " + std::to_string(num_dofs()) +
                 " DOF values, got " + std::to_string(dofs.size()));
  for (int i = 0; i < num_dofs(); ++i) {
    const auto& d = dofs_[i];
    if (!std::isfinite(dofs(i)))
      ThrowInvalid("hand '" + name_ + "': DOF '" + d.name + "' is not finite");
    if (dofs(i) < d.min - tolerance || dofs(i) > d.max + tolerance)
      ThrowInvalid("hand '" + name_ + "': DOF '" + d.name + "' = " + std::to_string(dofs(i)) +
                   " is outside [" + std::to_string(d.min) + ", " + std::to_string(d.max) + "] (" +
                   (d.type == JointType::kRevolute ? "rad" : "m") + ")");
  }
}

Eigen::VectorXd HandModel::ClampDofs(const Eigen::VectorXd& dofs) const {
  if (dofs.size() != num_dofs())
    ThrowInvalid("hand '" + name_ + "': expected " + std::to_string(num_dofs()) +
                 " DOF values, got " + std::to_string(dofs.size()));
  return dofs.cwiseMax(DofMin()).cwiseMin(DofMax());
}

Eigen::VectorXd HandModel::JointValues(const Eigen::VectorXd& dofs) const {
  return JointValues(dofs, {});
}

Eigen::VectorXd HandModel::JointValues(const Eigen::VectorXd& dofs,
                                       std::span<const std::optional<double>> stopped_at) const {
  CheckDofs(dofs);
  if (!stopped_at.empty() && static_cast<int>(stopped_at.size()) != num_dofs())
    ThrowInvalid("hand '" + name_ + "': stopped_at needs one entry per DOF (" +
                 std::to_string(num_dofs()) + "), got " + std::to_string(stopped_at.size()));
  Eigen::VectorXd q(static_cast<Eigen::Index>(joints_.size()));
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const auto& joint = joints_[j];
    double dof_value = dofs(joint.dof);
    if (!stopped_at.empty() && stopped_at[joint.dof]) {
      const auto& breakaway = dofs_[joint.dof].breakaway;
      const bool keeps_moving =
          breakaway &&
          std::find(breakaway->joints.begin(), breakaway->joints.end(), static_cast<int>(j)) !=
              breakaway->joints.end();
      if (!keeps_moving) dof_value = *stopped_at[joint.dof];
    }
    q(static_cast<Eigen::Index>(j)) = joint.ratio * dof_value + joint.offset;
  }
  return q;
}

std::vector<Eigen::Isometry3d> HandModel::LinkPosesFromJoints(
    const Eigen::VectorXd& joint_values) const {
  if (joint_values.size() != static_cast<Eigen::Index>(joints_.size()))
    ThrowInvalid("hand '" + name_ + "': expected " + std::to_string(joints_.size()) +
                 " joint values, got " + std::to_string(joint_values.size()));
  if (!joint_values.allFinite()) ThrowInvalid("hand '" + name_ + "': joint values not finite");
  std::vector<Eigen::Isometry3d> poses(links_.size(), Eigen::Isometry3d::Identity());
  for (std::size_t j = 0; j < joints_.size(); ++j) {
    const auto& joint = joints_[j];
    poses[joint.child] =
        poses[joint.parent] * joint.Transform(joint_values(static_cast<Eigen::Index>(j)));
  }
  return poses;
}

std::vector<Eigen::Isometry3d> HandModel::ForwardKinematics(const Eigen::VectorXd& dofs) const {
  return LinkPosesFromJoints(JointValues(dofs));
}

std::vector<JointAxis> HandModel::JointAxes(const Eigen::VectorXd& joint_values) const {
  const auto poses = LinkPosesFromJoints(joint_values);
  std::vector<JointAxis> axes;
  axes.reserve(joints_.size());
  for (const auto& joint : joints_) {
    const Eigen::Isometry3d frame = poses[joint.parent] * joint.origin;
    const Eigen::Vector3d local = joint.dh ? Eigen::Vector3d::UnitZ() : joint.axis;
    axes.push_back({frame.translation(), (frame.linear() * local).normalized()});
  }
  return axes;
}

std::vector<std::pair<int, Eigen::Vector3d>> HandModel::Fingertips(
    const std::vector<Eigen::Isometry3d>& link_poses) const {
  if (link_poses.size() != links_.size())
    ThrowInvalid("hand '" + name_ + "': expected " + std::to_string(links_.size()) +
                 " link poses, got " + std::to_string(link_poses.size()));
  std::vector<std::pair<int, Eigen::Vector3d>> tips;
  for (std::size_t i = 0; i < links_.size(); ++i)
    if (links_[i].fingertip)
      tips.emplace_back(static_cast<int>(i), link_poses[i] * *links_[i].fingertip);
  return tips;
}

Eigen::VectorXd HandModel::DofsFromEigengrasp(const Eigen::VectorXd& amplitudes) const {
  if (!eigengrasps_) ThrowInvalid("hand '" + name_ + "' has no eigengrasps");
  if (amplitudes.size() != static_cast<Eigen::Index>(eigengrasps_->directions.size()))
    ThrowInvalid("hand '" + name_ + "': expected " +
                 std::to_string(eigengrasps_->directions.size()) + " eigengrasp amplitudes, got " +
                 std::to_string(amplitudes.size()));
  Eigen::VectorXd dofs = eigengrasps_->origin;
  for (std::size_t i = 0; i < eigengrasps_->directions.size(); ++i)
    dofs += amplitudes(static_cast<Eigen::Index>(i)) * eigengrasps_->directions[i];
  return dofs;
}

Eigen::VectorXd HandModel::EigengraspAmplitudes(const Eigen::VectorXd& dofs) const {
  if (!eigengrasps_) ThrowInvalid("hand '" + name_ + "' has no eigengrasps");
  if (dofs.size() != num_dofs())
    ThrowInvalid("hand '" + name_ + "': expected " + std::to_string(num_dofs()) +
                 " DOF values, got " + std::to_string(dofs.size()));
  Eigen::MatrixXd a(num_dofs(), static_cast<Eigen::Index>(eigengrasps_->directions.size()));
  for (std::size_t i = 0; i < eigengrasps_->directions.size(); ++i)
    a.col(static_cast<Eigen::Index>(i)) = eigengrasps_->directions[i];
  return a.completeOrthogonalDecomposition().solve(dofs - eigengrasps_->origin);
}

std::filesystem::path HandsDir() {
  if (const char* env = std::getenv("CAPGRASP_HANDS_DIR"); env && *env) {
    if (!std::filesystem::is_directory(env))
      ThrowIo(std::string("CAPGRASP_HANDS_DIR=") + env + ": no such directory");
    return env;
  }
#ifdef CAPGRASP_HANDS_DIR
  const std::filesystem::path dir = CAPGRASP_HANDS_DIR;
#else
  // This file is <source>/common/capgrasp/hand/hand_model.cc; the hands live in <source>/hands.
  const std::filesystem::path dir =
      std::filesystem::path(__FILE__).parent_path().parent_path().parent_path().parent_path() /
      "hands";
#endif
  if (!std::filesystem::is_directory(dir))
    ThrowIo("hand descriptions not found at " + dir.string() +
            " (set CAPGRASP_HANDS_DIR to the directory holding barrett.json)");
  return dir;
}

HandModel LoadHand(std::string_view name) {
  return HandModel::Load(HandsDir() / (std::string(name) + ".json"));
}

}  // namespace capgrasp
