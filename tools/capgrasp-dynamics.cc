// capgrasp-dynamics: the dynamic grasp test (dynamics/dynamic_grasp.h) of one planned grasp,
// its outcome written as JSON; optionally the first, middle and final frames as pictures.
//
//   capgrasp-dynamics --grasps PLAN.json [--rank N] [options]
//
// Exit status: 0 when the test ran (whatever its outcome), 2 for bad usage or input, 1 for
// other failures.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "capgrasp/dynamics/dynamic_grasp.h"
#include "capgrasp/dynamics/dynamic_json.h"
#include "capgrasp/geometry/load.h"
#include "capgrasp/grasp/autograsp.h"
#include "capgrasp/hand/hand_model.h"
#include "capgrasp/util/cli_args.h"
#include "capgrasp/util/error.h"
#include "capgrasp/views/grasp_file.h"
#include "capgrasp/views/grasp_render.h"
#include "capgrasp/views/shaded_render.h"

namespace {

using capgrasp::UsageError;

constexpr const char* kUsage = R"(usage: capgrasp-dynamics --grasps PLAN.json [options]

Runs the dynamic grasp test of one grasp of a capgrasp-plan file: from its pre-grasp (palm pose,
DOFs), the hand's motors close on the object, free to move (no gravity, no table), and the
final contacts are judged by the Ferrari-Canny epsilon. Writes the outcome as JSON (stdout
unless --out):

  --grasps FILE     a capgrasp-plan output (its mesh, units, scale, hand and mu are used)
  --rank N          which grasp (default 0)
  --mesh FILE       another mesh for the object (with --units U, --scale S)
  --hand NAME       hand description hands/NAME.json (default: the file's)
  --mu MU           friction coefficient (default: the file's, else the hand's)
  --mass-kg M       object mass (default: density times the mesh's volume)
  --density D       kg/m^3 (default 1000)
  --seed N          quick-step reordering seed (default 1): same seed, same result
  --time-step S     seconds (default 0.0025)
  --pictures DIR    writes DIR/dynamics_first.png, dynamics_middle.png, dynamics_final.png
  --out FILE        write the JSON there instead of stdout

Output: {"outcome": "force_closure" | "weak" | "not_closed" | "ejected" | "approach_failed" |
"no_contact" | "simulation_error", "error", "state", "epsilon", "contacts": [{"point_m",
"normal", "link"}], "object_pose", "displacement_m", "rotation_rad", "object_radius_m",
"final_dofs", "final_joints", "steps", "time_s", "still", "initial_overlap_m",
"max_depth_m", "mass": {...}} plus "grasps_file", "rank", "mu", "seed", "static_epsilon"
(the plan's), "cpu_seconds". Contacts are in the object's frame at the end.
)";

double PositiveNumber(const std::string& text, const std::string& flag, bool allow_zero = false) {
  std::size_t used = 0;
  double x = 0;
  try {
    x = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(x) || x < 0 || (!allow_zero && x == 0))
    throw UsageError{flag + ": expected a " + (allow_zero ? "non-negative" : "positive") +
                     " number, got '" + text + "'"};
  return x;
}

void WritePictures(const std::filesystem::path& dir,
                   const capgrasp::HandModel& hand,
                   const capgrasp::Mesh& mesh,
                   const capgrasp::DynamicGraspResult& result) {
  if (result.frames.empty()) return;
  std::filesystem::create_directories(dir);
  const auto object = std::make_shared<const capgrasp::Mesh>(mesh);
  const double middle_time = 0.5 * result.frames.back().time_s;
  std::size_t middle = 0;
  for (std::size_t i = 0; i < result.frames.size(); ++i)
    if (std::abs(result.frames[i].time_s - middle_time) <
        std::abs(result.frames[middle].time_s - middle_time))
      middle = i;
  const std::pair<const char*, std::size_t> picks[] = {
      {"first", 0}, {"middle", middle}, {"final", result.frames.size() - 1}};
  // One view for the three frames: the default view of the pre-grasp, in the object's frame.
  capgrasp::GraspRenderOptions options;
  options.view_direction =
      capgrasp::DefaultGraspViewDirection(hand, result.frames.front().palm_in_object);
  for (const auto& [name, index] : picks) {
    const capgrasp::DynamicFrame& f = result.frames[index];
    capgrasp::GraspDrawing drawing;
    drawing.object = object;
    drawing.palm_pose = f.palm_in_object;
    drawing.dofs = hand.ClampDofs(result.final_dofs);
    drawing.joint_values = f.joints;
    for (const auto& c : f.contacts)
      drawing.contacts.push_back({.point = c.contact.point, .normal = c.contact.normal});
    // The view follows the object: directions are in its frame, which moves with it.
    capgrasp::GraspRenderOptions these = options;
    const Eigen::Matrix3d to_object =
        f.object_pose.linear().transpose() * result.frames.front().object_pose.linear();
    these.view_direction = to_object * *options.view_direction;
    these.up = to_object * options.up;
    const capgrasp::GraspImage picture = capgrasp::RenderGrasp(hand, drawing, these);
    const std::filesystem::path out = dir / (std::string("dynamics_") + name + ".png");
    capgrasp::WriteColourPng(out, picture.image.bgr);
    std::cerr << "capgrasp-dynamics: wrote " << out.string() << " (t = " << f.time_s << " s, "
              << f.contacts.size() << " contacts)\n";
  }
}

int Run(const std::vector<std::string>& argv) {
  const capgrasp::CliArgs args = capgrasp::ParseCliArgs(argv,
                                                        {"--grasps",
                                                         "--rank",
                                                         "--mesh",
                                                         "--units",
                                                         "--scale",
                                                         "--hand",
                                                         "--mu",
                                                         "--mass-kg",
                                                         "--density",
                                                         "--seed",
                                                         "--time-step",
                                                         "--pictures",
                                                         "--out"},
                                                        {});
  const std::string grasps_path = args.Required("--grasps");
  const int rank =
      args.Has("--rank") ? capgrasp::IntArg(*args.Get("--rank"), "--rank", 0, 1000000) : 0;
  if (args.Has("--mass-kg") && args.Has("--density"))
    throw UsageError{"--mass-kg and --density: give one of them"};
  const capgrasp::GraspFile file = capgrasp::ReadGraspFile(grasps_path);
  const capgrasp::GraspFileEntry& grasp = file.Rank(rank);
  const capgrasp::HandModel hand = capgrasp::LoadHand(args.Get("--hand").value_or(file.hand));
  if (grasp.pregrasp_dofs.size() != hand.num_dofs())
    throw capgrasp::Error(capgrasp::ErrorKind::kInvalidInput,
                          grasps_path + ": grasps[rank " + std::to_string(rank) +
                              "].pregrasp_dofs: " + std::to_string(grasp.pregrasp_dofs.size()) +
                              " values, the hand has " + std::to_string(hand.num_dofs()) + " DOFs");
  capgrasp::MeshLoadOptions load;
  std::string mesh_path = file.mesh.string();
  double scale = file.scale;
  load.units = file.units;
  if (auto m = args.Get("--mesh")) {
    mesh_path = *m;
    load.units = capgrasp::LengthUnit::kMetre;
    scale = 1.0;
  }
  if (auto u = args.Get("--units")) load.units = capgrasp::ParseLengthUnit(*u);
  if (auto s = args.Get("--scale")) scale = PositiveNumber(*s, "--scale");
  capgrasp::Mesh mesh = capgrasp::LoadMesh(mesh_path, load);
  if (scale != 1.0) mesh.Scale(scale);
  const capgrasp::GraspObject object(mesh);

  capgrasp::DynamicGraspOptions options;
  options.quality.mu = file.mu.value_or(hand.friction().mu);
  if (auto mu = args.Get("--mu")) options.quality.mu = PositiveNumber(*mu, "--mu", true);
  if (auto m = args.Get("--mass-kg")) options.mass.mass_kg = PositiveNumber(*m, "--mass-kg");
  if (auto d = args.Get("--density")) options.mass.density_kg_m3 = PositiveNumber(*d, "--density");
  if (auto s = args.Get("--seed"))
    options.seed = static_cast<std::uint64_t>(capgrasp::IntArg(*s, "--seed", 0, 2147483647));
  if (auto t = args.Get("--time-step")) options.time_step_s = PositiveNumber(*t, "--time-step");
  if (args.Has("--pictures")) options.record_every = 4;

  const std::clock_t c0 = std::clock();
  const capgrasp::DynamicGraspResult result =
      capgrasp::RunDynamicGrasp(hand, object, grasp.palm_pose, grasp.pregrasp_dofs, options);
  const double cpu = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;

  nlohmann::ordered_json out;
  out["grasps_file"] = grasps_path;
  out["rank"] = rank;
  out["mesh"] = mesh_path;
  out["hand"] = hand.name();
  out["mu"] = options.quality.mu;
  out["seed"] = options.seed;
  out["static_epsilon"] = grasp.epsilon ? nlohmann::ordered_json(*grasp.epsilon) : nullptr;
  out["cpu_seconds"] = cpu;
  const nlohmann::ordered_json outcome = capgrasp::DynamicGraspResultJson(hand, result);
  for (const auto& [key, value] : outcome.items()) out[key] = value;
  const std::string text = out.dump(1) + "\n";
  if (auto f = args.Get("--out")) {
    std::ofstream stream(*f, std::ios::binary);
    if (!stream) capgrasp::ThrowIo(*f + ": cannot open for writing");
    stream << text;
    if (!stream) capgrasp::ThrowIo(*f + ": write error");
  } else {
    std::cout << text;
  }
  if (auto dir = args.Get("--pictures")) WritePictures(*dir, hand, mesh, result);
  std::cerr << "capgrasp-dynamics: " << capgrasp::DynamicOutcomeName(result.outcome) << " (epsilon "
            << result.quality.epsilon << ", " << result.contacts.size()
            << " contacts, object moved " << result.displacement_m * 1e3 << " mm) after "
            << result.steps << " steps, " << cpu << " s CPU\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  for (const std::string& a : args) {
    if (a == "--help" || a == "-h") {
      std::cout << kUsage;
      return 0;
    }
  }
  try {
    return Run(args);
  } catch (const UsageError& e) {
    std::cerr << "capgrasp-dynamics: " << e.message << "\n(see capgrasp-dynamics --help)\n";
    return 2;
  } catch (const capgrasp::Error& e) {
    std::cerr << "capgrasp-dynamics: " << capgrasp::ErrorKindName(e.kind()) << ": " << e.what()
              << "\n";
    return e.kind() == capgrasp::ErrorKind::kInvalidInput ? 2 : 1;
  } catch (const std::exception& e) {
    std::cerr << "capgrasp-dynamics: " << e.what() << "\n";
    return 1;
  }
}
