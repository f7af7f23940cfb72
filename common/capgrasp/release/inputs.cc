#include "capgrasp/release/inputs.h"

#include <nlohmann/json.hpp>

#include "capgrasp/util/error.h"
#include "capgrasp/util/sha256.h"

namespace capgrasp::release {
namespace fs = std::filesystem;

std::string DescribeInputsJson(const std::vector<fs::path>& inputs, const SourceOptions& options) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (const auto& input : inputs) {
    std::error_code ec;
    const fs::path path = fs::weakly_canonical(input, ec);
    if (ec || !fs::exists(path)) ThrowIo(input.string() + ": no such input");
    const bool directory = fs::is_directory(path);
    const fs::path base = directory ? path : path.parent_path();
    Sha256 hash;
    std::uintmax_t total = 0;
    if (!directory) {
      std::uintmax_t bytes = 0;
      hash.Update(Sha256File(path, &bytes));
      total += bytes;
    }
    const Sources found = DiscoverSources({path}, options);
    nlohmann::ordered_json files = nlohmann::ordered_json::object();
    for (const auto& item : found.items) {
      std::uintmax_t bytes = 0;
      const std::string file_hash = Sha256File(item.path, &bytes);
      const std::string relative = item.path.lexically_relative(base).generic_string();
      hash.Update(relative);
      hash.Update("\n" + file_hash + "\n");
      files[relative] = file_hash;
      total += bytes;
    }
    out.push_back({{"path", path.string()},
                   {"kind", directory ? "directory" : "file"},
                   {"sha256", hash.HexDigest()},
                   {"files", found.items.size()},
                   {"bytes", total},
                   {"file_sha256", files}});
  }
  return out.dump();
}

std::string DescribeFileJson(const fs::path& path) {
  if (path.empty()) return "null";
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  if (ec || !fs::is_regular_file(canonical)) ThrowIo(path.string() + ": no such file");
  nlohmann::ordered_json j = {{"path", canonical.string()}, {"sha256", Sha256File(canonical)}};
  return j.dump();
}

}  // namespace capgrasp::release
