// Flag parsing shared by the command-line tools: "--flag value" and "--switch" arguments into
// a map, with UsageError for a repeated (unless declared repeatable), unknown or value-less flag
// (tools exit 2 on it). Plain functions over values: thread-safe.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace capgrasp {

struct UsageError {
  std::string message;
};

struct CliArgs {
  std::map<std::string, std::string> values;  // flag -> value ("" for switches; the last)
  std::map<std::string, std::vector<std::string>> repeated;  // repeatable flag -> every value
  bool Has(const std::string& flag) const { return values.count(flag) > 0; }
  std::optional<std::string> Get(const std::string& flag) const;
  std::string Required(const std::string& flag) const;          // UsageError "<flag> is required"
  std::vector<std::string> All(const std::string& flag) const;  // a repeatable flag's values
};

// `gather`: flags whose value may be spread over several arguments ("a,b" or "a b ..."): the
// following non-flag arguments are joined with commas until `count` items are collected
// (capgrasp-render's 16-number --pose). `repeatable`: valued flags that may be given more than
// once (capgrasp-build's --input), in order in All().
CliArgs ParseCliArgs(const std::vector<std::string>& argv,
                     const std::vector<std::string>& valued,
                     const std::vector<std::string>& switches,
                     const std::map<std::string, int>& gather = {},
                     const std::vector<std::string>& repeatable = {});

// An integer flag value in [lo, hi]; UsageError otherwise.
int IntArg(const std::string& text, const std::string& flag, long long lo, long long hi);

}  // namespace capgrasp
