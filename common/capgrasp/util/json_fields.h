// Strict reading of a JSON object into an options struct: each FromJson takes every key it
// knows with Get (a missing key or one of the wrong type throws Error(kInvalidInput) naming
// its path, "sift.contrast_threshold"), then Done() throws naming any key left unread. So the
// key a writer writes is the key a reader reads, and nothing falls back to a default.
// A JsonFields is a short-lived local; it is not shared between threads.
#pragma once

#include <concepts>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "capgrasp/util/error.h"

namespace capgrasp {

class JsonFields {
 public:
  // `where` names the object in messages ("release parameters", "sift").
  JsonFields(const nlohmann::json& object, std::string where);

  template <typename T>
  T Get(const std::string& key) {
    const nlohmann::json& v = Raw(key);
    if constexpr (std::same_as<T, bool>) {
      if (!v.is_boolean()) WrongType(key, "a boolean");
    } else if constexpr (std::integral<T>) {
      if (!v.is_number_integer()) WrongType(key, "an integer");
      if constexpr (std::unsigned_integral<T>)
        if (v.is_number_integer() && !v.is_number_unsigned() && v.get<std::int64_t>() < 0)
          WrongType(key, "a non-negative integer");
    } else if constexpr (std::floating_point<T>) {
      if (!v.is_number()) WrongType(key, "a number");
    } else if constexpr (std::same_as<T, std::string>) {
      if (!v.is_string()) WrongType(key, "a string");
    }
    return v.get<T>();
  }
  // The value at `key` as it is (for nested objects and arrays); missing: throws.
  const nlohmann::json& Raw(const std::string& key);
  bool Has(const std::string& key) const { return object_.contains(key); }
  // "where.key", for messages about a value read from here.
  std::string Path(const std::string& key) const;
  // Throws naming the first key no Get or Raw read.
  void Done() const;

 private:
  [[noreturn]] void WrongType(const std::string& key, const char* wanted) const;

  const nlohmann::json& object_;
  std::string where_;
  std::set<std::string> read_;
};

// Parses `text` as a JSON object; throws Error(kInvalidInput) naming `where` when it is not.
nlohmann::json ParseJsonObject(const std::string& text, const std::string& where);

}  // namespace capgrasp
