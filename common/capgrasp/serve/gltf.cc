#include "capgrasp/serve/gltf.h"

#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>

#include "capgrasp/util/error.h"

namespace capgrasp::serve {
namespace {

using Json = nlohmann::json;

void Append(std::string& out, const void* data, std::size_t bytes) {
  out.append(static_cast<const char*>(data), bytes);
}

void AppendU32(std::string& out, std::uint32_t v) { Append(out, &v, 4); }  // GLB is little-endian

}  // namespace

std::string MeshesToGlb(std::span<const NamedMesh> meshes) {
  std::string bin;
  Json nodes = Json::array(), gl_meshes = Json::array(), accessors = Json::array(),
       views = Json::array(), scene_nodes = Json::array();
  for (const NamedMesh& nm : meshes) {
    Json node = {{"name", nm.name}};
    scene_nodes.push_back(nodes.size());
    if (nm.mesh && !nm.mesh->empty()) {
      const Mesh& m = *nm.mesh;
      Eigen::Vector3f lo = m.vertices.front(), hi = lo;
      for (const Eigen::Vector3f& v : m.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      const std::size_t pos_offset = bin.size();
      for (const Eigen::Vector3f& v : m.vertices) Append(bin, v.data(), 12);
      const std::size_t idx_offset = bin.size();
      for (const Eigen::Vector3i& t : m.triangles)
        for (int k = 0; k < 3; ++k) {
          if (t[k] < 0 || static_cast<std::size_t>(t[k]) >= m.vertices.size())
            ThrowInvalid("mesh '" + nm.name + "': triangle index " + std::to_string(t[k]) +
                         " out of range");
          AppendU32(bin, static_cast<std::uint32_t>(t[k]));
        }
      const std::size_t view = views.size();
      views.push_back({{"buffer", 0},
                       {"byteOffset", pos_offset},
                       {"byteLength", idx_offset - pos_offset},
                       {"target", 34962}});
      views.push_back({{"buffer", 0},
                       {"byteOffset", idx_offset},
                       {"byteLength", bin.size() - idx_offset},
                       {"target", 34963}});
      const std::size_t acc = accessors.size();
      accessors.push_back({{"bufferView", view},
                           {"componentType", 5126},
                           {"count", m.vertices.size()},
                           {"type", "VEC3"},
                           {"min", {lo.x(), lo.y(), lo.z()}},
                           {"max", {hi.x(), hi.y(), hi.z()}}});
      accessors.push_back({{"bufferView", view + 1},
                           {"componentType", 5125},
                           {"count", 3 * m.triangles.size()},
                           {"type", "SCALAR"}});
      node["mesh"] = gl_meshes.size();
      gl_meshes.push_back(
          {{"name", nm.name},
           {"primitives",
            Json::array(
                {{{"attributes", {{"POSITION", acc}}}, {"indices", acc + 1}, {"mode", 4}}})}});
    }
    nodes.push_back(node);
  }
  Json doc = {{"asset", {{"version", "2.0"}, {"generator", "capgrasp-serve"}}},
              {"scene", 0},
              {"scenes", Json::array({{{"nodes", scene_nodes}}})},
              {"nodes", nodes}};
  if (!gl_meshes.empty()) {
    doc["meshes"] = gl_meshes;
    doc["accessors"] = accessors;
    doc["bufferViews"] = views;
    doc["buffers"] = Json::array({{{"byteLength", bin.size()}}});
  }
  std::string json = doc.dump();
  while (json.size() % 4) json += ' ';
  while (bin.size() % 4) bin += '\0';
  std::string out;
  const std::size_t total = 12 + 8 + json.size() + (bin.empty() ? 0 : 8 + bin.size());
  AppendU32(out, 0x46546C67);  // "glTF"
  AppendU32(out, 2);
  AppendU32(out, static_cast<std::uint32_t>(total));
  AppendU32(out, static_cast<std::uint32_t>(json.size()));
  AppendU32(out, 0x4E4F534A);  // "JSON"
  out += json;
  if (!bin.empty()) {
    AppendU32(out, static_cast<std::uint32_t>(bin.size()));
    AppendU32(out, 0x004E4942);  // "BIN"
    out += bin;
  }
  return out;
}

}  // namespace capgrasp::serve
