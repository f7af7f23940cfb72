#include "capgrasp/util/json_fields.h"

namespace capgrasp {

JsonFields::JsonFields(const nlohmann::json& object, std::string where)
    : object_(object), where_(std::move(where)) {
  if (!object_.is_object()) ThrowInvalid(where_ + ": not a JSON object");
}

const nlohmann::json& JsonFields::Raw(const std::string& key) {
  const auto it = object_.find(key);
  if (it == object_.end()) ThrowInvalid(Path(key) + ": missing");
  read_.insert(key);
  return *it;
}

std::string JsonFields::Path(const std::string& key) const { return where_ + "." + key; }

void JsonFields::Done() const {
  for (const auto& [key, value] : object_.items())
    if (!read_.count(key)) ThrowInvalid(Path(key) + ": unknown key");
}

void JsonFields::WrongType(const std::string& key, const char* wanted) const {
  ThrowInvalid(Path(key) + ": expected " + wanted + ", got " + object_.at(key).dump());
}

nlohmann::json ParseJsonObject(const std::string& text, const std::string& where) {
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded()) ThrowInvalid(where + ": not valid JSON");
  if (!j.is_object()) ThrowInvalid(where + ": not a JSON object");
  return j;
}

}  // namespace capgrasp
