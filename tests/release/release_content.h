// Everything a release holds except timestamps and timings, as one string: the rows that must
// be equal between a killed-and-resumed build and a clean one, or between --jobs 1 and 2.
#pragma once

#include <filesystem>
#include <string>

#include "capgrasp/store/sqlite.h"

namespace capgrasp::testing {

inline std::string ReleaseContent(const std::filesystem::path& path) {
  store::Database db(path, store::Database::Mode::kReadOnly);
  std::string text;
  auto dump = [&](const std::string& sql) {
    text += sql + "\n";
    auto st = db.Prepare(sql);
    while (st.Step()) {
      for (int c = 0; c < st.ColumnCount(); ++c) {
        // Every value as its bytes: numbers by their text, blobs byte for byte.
        const auto blob = st.Blob(c);
        text.append(reinterpret_cast<const char*>(blob.data()), blob.size());
        text += '|';
      }
      text += '\n';
    }
  };
  dump(
      "SELECT model_id, name, class, source_path, num_vertices, num_triangles, surface_area_m2, "
      "volume_m3, com_x_m, com_y_m, com_z_m, sphere_radius_m, obb_axes FROM models ORDER BY 1");
  dump("SELECT model_id, vertices, triangles FROM meshes ORDER BY 1");
  dump("SELECT instance_id, model_id, scale, sphere_radius_m FROM model_instances ORDER BY 1");
  dump(
      "SELECT model_id, view_index, dir_x, dir_y, dir_z, pixels, depth_min_m, depth_max_m, "
      "image_png FROM views ORDER BY 1, 2");
  dump("SELECT model_id, stage FROM model_stages ORDER BY 1, 2");
  dump("SELECT source_path, reason FROM rejects ORDER BY 1");
  dump("SELECT parameters_json, release_id FROM release");
  const auto has = [&](const char* table) {
    auto st = db.Prepare("SELECT COUNT(*) FROM sqlite_master WHERE name = ?1");
    st.Bind(1, table);
    return st.Step() && st.Int(0) > 0;
  };
  if (has("view_features")) {
    dump("SELECT * FROM view_features ORDER BY 1, 2");
    dump("SELECT words, dims, vectors, training_features, iterations FROM codebook");
    dump("SELECT * FROM view_bags ORDER BY 1, 2");
  }
  if (has("grasps")) dump("SELECT * FROM grasps ORDER BY 1, 2");
  if (has("fit_priors")) dump("SELECT * FROM fit_priors ORDER BY 1, 2, 3");
  if (has("neighbours")) {
    dump("SELECT * FROM neighbours ORDER BY 1, 2");
    dump("SELECT * FROM crosstests ORDER BY 1, 2, 3");
  }
  return text;
}

}  // namespace capgrasp::testing
