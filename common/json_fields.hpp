#pragma once
// Strict reading of JSON objects: unknown keys, wrong types, missing fields and
// non-finite numbers are InputErrors that name the field ("design.m_b") and the rule.
#include <cmath>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.hpp"

namespace fizzy::json_fields {

using nlohmann::json;

inline std::string join(const std::string& where, const std::string& key) {
  return where.empty() ? key : where + "." + key;
}

inline void require_object(const json& j, const std::string& where) {
  if (!j.is_object()) throw InputError("'" + where + "' must be a JSON object");
}

// Every key of `j` must be one of `allowed`.
inline void check_keys(const json& j, const std::string& where,
                       std::initializer_list<const char*> allowed) {
  require_object(j, where);
  for (const auto& [key, value] : j.items()) {
    bool ok = false;
    for (const char* a : allowed) ok = ok || key == a;
    if (!ok) {
      std::string list;
      for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
      throw InputError("unknown field '" + join(where, key) + "' (allowed: " + list + ")");
    }
  }
}

inline double as_number(const json& v, const std::string& name) {
  if (!v.is_number()) throw InputError("'" + name + "' must be a number");
  const double x = v.get<double>();
  if (!std::isfinite(x)) throw InputError("'" + name + "' must be finite");
  return x;
}

inline std::optional<double> optional_number(const json& j, const std::string& where,
                                             const char* key) {
  if (!j.contains(key)) return std::nullopt;
  return as_number(j.at(key), join(where, key));
}

inline double number(const json& j, const std::string& where, const char* key) {
  if (!j.contains(key)) throw InputError("missing field '" + join(where, key) + "'");
  return as_number(j.at(key), join(where, key));
}

// Overwrite x with j[key] when present (options structs read from JSON over defaults).
inline void optional_into(const json& j, const std::string& where, const char* key, double& x) {
  if (j.contains(key)) x = number(j, where, key);
}
// Integer fields: a whole number inside int's range (a cast of 1e10 or 2.5 would wrap or
// truncate silently and then fail a range check with the wrong words).
inline void optional_into(const json& j, const std::string& where, const char* key, int& x) {
  if (!j.contains(key)) return;
  const std::string name = join(where, key);
  const double v = number(j, where, key);
  if (v != std::floor(v)) throw InputError("'" + name + "' must be a whole number");
  constexpr double lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
  if (v < lo || v > hi) {
    throw InputError("'" + name + "' is out of range (at most " + std::to_string(std::numeric_limits<int>::max()) +
                     " in magnitude)");
  }
  x = static_cast<int>(v);
}
inline void optional_into(const json& j, const std::string& where, const char* key, bool& x) {
  if (!j.contains(key)) return;
  if (!j.at(key).is_boolean()) throw InputError("'" + join(where, key) + "' must be true or false");
  x = j.at(key).get<bool>();
}

inline std::vector<double> number_array(const json& j, const std::string& where,
                                        const char* key, std::size_t n) {
  const std::string name = join(where, key);
  if (!j.contains(key)) throw InputError("missing field '" + name + "'");
  const json& v = j.at(key);
  if (!v.is_array() || v.size() != n) {
    throw InputError("'" + name + "' must be an array of " + std::to_string(n) + " numbers");
  }
  std::vector<double> out;
  for (std::size_t i = 0; i < n; ++i) {
    out.push_back(as_number(v[i], name + "[" + std::to_string(i) + "]"));
  }
  return out;
}

inline std::string string(const json& j, const std::string& where, const char* key) {
  const std::string name = join(where, key);
  if (!j.contains(key)) throw InputError("missing field '" + name + "'");
  if (!j.at(key).is_string()) throw InputError("'" + name + "' must be a string");
  return j.at(key).get<std::string>();
}

}  // namespace fizzy::json_fields
