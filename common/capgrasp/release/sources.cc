#include "capgrasp/release/sources.h"

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>

#include "capgrasp/geometry/load.h"
#include "capgrasp/util/error.h"
#include "capgrasp/util/strings.h"

namespace capgrasp::release {
namespace fs = std::filesystem;
namespace {

// Model names: the file stem, or the folder's name for generic stems (YCB's */model.obj).
std::string ModelName(const fs::path& file) {
  static const std::set<std::string> kGeneric = {
      "model", "mesh", "textured", "textured_simple", "nontextured", "model_normalized", "scene"};
  const std::string stem = file.stem().string();
  if (kGeneric.count(ToLower(stem)) && file.has_parent_path())
    return file.parent_path().filename().string();
  return stem;
}

// CSV line split with double-quote support.
std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"' && i + 1 < line.size() && line[i + 1] == '"')
        cur += '"', ++i;
      else if (c == '"')
        quoted = false;
      else
        cur += c;
    } else if (c == '"') {
      quoted = true;
    } else if (c == ',') {
      out.push_back(Trim(cur));
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(Trim(cur));
  return out;
}

std::vector<fs::path> MeshFilesUnder(const fs::path& dir, std::size_t& ignored) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec),
       end;
       it != end;
       it.increment(ec)) {
    if (ec) ThrowIo(dir.string() + ": cannot list: " + ec.message());
    if (!it->is_regular_file(ec)) continue;
    if (IsMeshFileExtension(it->path()))
      files.push_back(it->path());
    else
      ++ignored;
  }
  std::sort(files.begin(), files.end());
  return files;
}

void AddManifest(const fs::path& csv, Sources& out) {
  std::ifstream in(csv);
  if (!in) ThrowIo(csv.string() + ": cannot open manifest");
  std::string line;
  if (!std::getline(in, line)) ThrowInvalid(csv.string() + ": manifest is empty");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  const auto header = SplitCsvLine(line);
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < header.size(); ++i) col[ToLower(header[i])] = i;
  for (const char* required : {"name", "mesh"}) {
    if (!col.count(required))
      ThrowInvalid(csv.string() + ": manifest header lacks the column '" + required +
                   "' (expected name,mesh,units[,class][,mass_kg][,size_m])");
  }
  const fs::path base = fs::absolute(csv).parent_path();
  int row = 1;
  while (std::getline(in, line)) {
    ++row;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (Trim(line).empty() || Trim(line)[0] == '#') continue;
    const auto cells = SplitCsvLine(line);
    auto cell = [&](const char* name) -> std::string {
      auto it = col.find(name);
      return it != col.end() && it->second < cells.size() ? cells[it->second] : std::string();
    };
    const std::string where = csv.string() + ":" + std::to_string(row);
    SourceItem item;
    item.name = cell("name");
    const std::string mesh = cell("mesh");
    try {
      if (item.name.empty()) ThrowInvalid("column 'name' is empty");
      if (mesh.empty()) ThrowInvalid("column 'mesh' is empty");
      item.path = fs::weakly_canonical(base / mesh);
      item.units = col.count("units") ? ParseLengthUnit(cell("units")) : LengthUnit::kUnitless;
      if (const auto c = cell("class"); !c.empty()) item.class_name = c;
      if (const auto m = cell("mass_kg"); !m.empty()) {
        item.mass_kg = ParseDouble(m, "mass_kg");
        if (!(*item.mass_kg > 0)) ThrowInvalid("mass_kg must be positive, got " + m);
      }
      if (const auto s = cell("size_m"); !s.empty()) {
        item.size_m = ParseDouble(s, "size_m");
        if (!(*item.size_m > 0)) ThrowInvalid("size_m must be positive, got " + s);
      }
      out.items.push_back(std::move(item));
    } catch (const Error& e) {
      out.rejects.push_back({item.name.empty() ? "row " + std::to_string(row) : item.name,
                             mesh.empty() ? where : (base / mesh).string(),
                             where + ": " + e.what()});
    }
  }
}

// Matches a .cla id to a file stem: equal, or the stem is a letter prefix plus the id
// (CAPOD names files m1.obj for id 1).
bool StemMatchesId(const std::string& stem, const std::string& id) {
  if (stem == id) return true;
  if (stem.size() <= id.size() || stem.compare(stem.size() - id.size(), id.size(), id) != 0)
    return false;
  const std::string prefix = stem.substr(0, stem.size() - id.size());
  const bool id_numeric = std::all_of(id.begin(), id.end(), ::isdigit);
  return id_numeric && std::all_of(prefix.begin(), prefix.end(), ::isalpha);
}

void AddClaInput(const fs::path& cla, const SourceOptions& options, Sources& out) {
  const Classification classes = ReadClassification(cla);
  std::size_t ignored = 0;
  const auto files = MeshFilesUnder(fs::absolute(cla).parent_path(), ignored);
  std::map<std::string, std::vector<fs::path>> by_stem;
  for (const auto& f : files) by_stem[f.stem().string()].push_back(f);
  for (const auto& [id, cls] : classes.members) {
    std::vector<fs::path> hits;
    if (auto it = by_stem.find(id); it != by_stem.end()) hits = it->second;
    if (hits.empty()) {
      for (const auto& [stem, paths] : by_stem)
        if (StemMatchesId(stem, id)) hits.insert(hits.end(), paths.begin(), paths.end());
    }
    if (hits.size() != 1) {
      out.rejects.push_back({id,
                             cla.string() + "#" + id,
                             cla.string() + ": model id '" + id + "' matches " +
                                 std::to_string(hits.size()) + " mesh files (expected one)"});
      continue;
    }
    SourceItem item;
    item.name = id;
    item.path = fs::weakly_canonical(hits.front());
    item.units = options.directory_units;
    item.class_name = cls;
    out.items.push_back(std::move(item));
  }
}

}  // namespace

std::optional<std::string> Classification::ClassOf(const std::string& stem) const {
  for (const auto& [id, cls] : members)
    if (id == stem) return cls;
  for (const auto& [id, cls] : members)
    if (StemMatchesId(stem, id)) return cls;
  return std::nullopt;
}

Classification ReadClassification(const fs::path& cla) {
  std::ifstream in(cla);
  if (!in) ThrowIo(cla.string() + ": cannot open classification file");
  std::vector<std::string> tokens_line;
  std::string line;
  int lineno = 0;
  auto next = [&](std::vector<std::string>& tok) {
    while (std::getline(in, line)) {
      ++lineno;
      std::istringstream ss(line);
      tok.clear();
      for (std::string t; ss >> t;) tok.push_back(t);
      if (!tok.empty()) return true;
    }
    return false;
  };
  std::vector<std::string> tok;
  if (!next(tok) || tok.size() < 2 || tok[0] != "PSB")
    ThrowInvalid(cla.string() + ":" + std::to_string(lineno) +
                 ": not a .cla file (expected the header 'PSB 1')");
  if (!next(tok) || tok.size() != 2)
    ThrowInvalid(cla.string() + ":" + std::to_string(lineno) +
                 ": expected '<number of classes> <number of models>'");
  const auto num_classes = ParseInt(tok[0], cla.string() + " class count");
  const auto num_models = ParseInt(tok[1], cla.string() + " model count");
  Classification out;
  for (long long c = 0; c < num_classes; ++c) {
    if (!next(tok) || tok.size() != 3)
      ThrowInvalid(cla.string() + ":" + std::to_string(lineno) +
                   ": expected '<class> <parent> <number of members>'");
    const std::string cls = tok[0];
    const auto members = ParseInt(tok[2], cla.string() + ":" + std::to_string(lineno));
    for (long long m = 0; m < members; ++m) {
      if (!next(tok) || tok.size() != 1)
        ThrowInvalid(cla.string() + ":" + std::to_string(lineno) +
                     ": expected a model id of class " + cls);
      out.members.emplace_back(tok[0], cls);
    }
  }
  if (static_cast<long long>(out.members.size()) != num_models)
    ThrowInvalid(cla.string() + ": header says " + std::to_string(num_models) + " models, found " +
                 std::to_string(out.members.size()));
  return out;
}

Sources DiscoverSources(const std::vector<fs::path>& inputs, const SourceOptions& options) {
  Sources out;
  std::optional<Classification> classes;
  if (options.classes) classes = ReadClassification(*options.classes);
  for (const auto& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      for (const auto& f : MeshFilesUnder(input, out.ignored_files)) {
        SourceItem item;
        item.name = ModelName(f);
        item.path = fs::weakly_canonical(f);
        item.units = options.directory_units;
        if (classes) item.class_name = classes->ClassOf(f.stem().string());
        out.items.push_back(std::move(item));
      }
    } else if (fs::is_regular_file(input, ec)) {
      const std::string ext = ToLower(input.extension().string());
      if (ext == ".csv")
        AddManifest(input, out);
      else if (ext == ".cla")
        AddClaInput(input, options, out);
      else if (IsMeshFileExtension(input)) {
        SourceItem item;
        item.name = ModelName(input);
        item.path = fs::weakly_canonical(input);
        item.units = options.directory_units;
        if (classes) item.class_name = classes->ClassOf(input.stem().string());
        out.items.push_back(std::move(item));
      } else {
        ThrowInvalid(input.string() +
                     ": --input must be a directory, a manifest .csv, a .cla file or a mesh");
      }
    } else {
      ThrowIo(input.string() + ": input does not exist");
    }
  }
  // The same file named twice (two inputs overlapping) is ingested once.
  std::set<fs::path> seen;
  std::vector<SourceItem> unique;
  for (auto& item : out.items)
    if (seen.insert(item.path).second) unique.push_back(std::move(item));
  out.items = std::move(unique);
  return out;
}

}  // namespace capgrasp::release
