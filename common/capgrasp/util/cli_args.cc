#include "capgrasp/util/cli_args.h"

#include <algorithm>

#include "capgrasp/util/strings.h"

namespace capgrasp {

std::optional<std::string> CliArgs::Get(const std::string& flag) const {
  auto it = values.find(flag);
  return it == values.end() ? std::nullopt : std::optional<std::string>(it->second);
}

std::string CliArgs::Required(const std::string& flag) const {
  auto it = values.find(flag);
  if (it == values.end()) throw UsageError{flag + " is required"};
  return it->second;
}

std::vector<std::string> CliArgs::All(const std::string& flag) const {
  auto it = repeated.find(flag);
  return it == repeated.end() ? std::vector<std::string>{} : it->second;
}

CliArgs ParseCliArgs(const std::vector<std::string>& argv,
                     const std::vector<std::string>& valued,
                     const std::vector<std::string>& switches,
                     const std::map<std::string, int>& gather,
                     const std::vector<std::string>& repeatable) {
  auto is_in = [](const std::vector<std::string>& list, const std::string& s) {
    return std::find(list.begin(), list.end(), s) != list.end();
  };
  auto count_items = [](const std::string& s) {
    int n = 0;
    for (const std::string& item : SplitString(s, ',')) n += !item.empty();
    return n;
  };
  CliArgs args;
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& flag = argv[i];
    const bool repeats = is_in(repeatable, flag);
    if (args.Has(flag) && !repeats) throw UsageError{flag + " given twice"};
    if (is_in(switches, flag)) {
      args.values[flag] = "";
    } else if (is_in(valued, flag)) {
      if (i + 1 >= argv.size()) throw UsageError{flag + " needs a value"};
      std::string value = argv[++i];
      if (auto g = gather.find(flag); g != gather.end()) {
        while (count_items(value) < g->second && i + 1 < argv.size() &&
               argv[i + 1].rfind("--", 0) != 0) {
          value += "," + argv[++i];
        }
        std::string compact;  // drop empty items left by "a, b" spellings
        for (const std::string& item : SplitString(value, ',')) {
          if (item.empty()) continue;
          compact += (compact.empty() ? "" : ",") + item;
        }
        value = compact;
      }
      args.values[flag] = value;
      if (repeats) args.repeated[flag].push_back(value);
    } else {
      throw UsageError{"unknown argument '" + flag + "'"};
    }
  }
  return args;
}

int IntArg(const std::string& text, const std::string& flag, long long lo, long long hi) {
  const long long v = ParseInt(text, flag);
  if (v < lo || v > hi)
    throw UsageError{flag + ": " + text + " is out of range [" + std::to_string(lo) + ", " +
                     std::to_string(hi) + "]"};
  return static_cast<int>(v);
}

}  // namespace capgrasp
