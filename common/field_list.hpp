#pragma once
// One field list per options struct: the JSON names of its fields, written once, from
// which both directions follow. An options struct declares
//
//   static constexpr auto Fields() {
//     using F = PpoOptions;
//     return std::tuple{field("n_steps", &F::n_steps), field("gamma", &F::gamma), ...};
//   }
//
// and fields_to_json(o) writes every field while fields_from_json(j, where, o) reads the
// ones present over o's values with the strict readers of common/json_fields.hpp: an unknown
// key is refused naming the allowed ones, a wrong type or a non-finite number names the
// field ("ppo.gamma"). (Hand-written because nlohmann's NLOHMANN_DEFINE_TYPE_* macros
// neither refuse unknown keys nor name the field in their errors.) The caller still runs
// the struct's IsValid, so range rules stay where they are.
//
// Field kinds: double, int, bool, std::string; a nested options struct
// (its own ToJson() and FromJson(j, where)); and nullable_number, a double whose NaN is
// written and read as JSON null ("not set").
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include <nlohmann/json.hpp>

#include "common/json_fields.hpp"

namespace fizzy::json_fields {

template <class T, class M>
struct Field {
  const char* key;
  M T::*member;
  bool nullable = false;  // a double written as null when NaN, and read back from null
};

template <class T, class M>
constexpr Field<T, M> field(const char* key, M T::*member) {
  return {key, member};
}
template <class T>
constexpr Field<T, double> nullable_number(const char* key, double T::*member) {
  return {key, member, true};
}

namespace detail {

inline json value_to_json(double x, bool nullable) {
  return nullable && std::isnan(x) ? json(nullptr) : json(x);
}
template <class M>
json value_to_json(const M& x, bool) {
  if constexpr (requires { x.ToJson(); }) {
    return x.ToJson();
  } else {
    return json(x);
  }
}

inline void read_value(const json& j, const std::string& where, const char* key, double& x, bool nullable) {
  if (nullable && j.at(key).is_null()) {
    x = std::numeric_limits<double>::quiet_NaN();
  } else {
    x = number(j, where, key);
  }
}
inline void read_value(const json& j, const std::string& where, const char* key, int& x, bool) {
  optional_into(j, where, key, x);
}
inline void read_value(const json& j, const std::string& where, const char* key, bool& x, bool) {
  optional_into(j, where, key, x);
}
inline void read_value(const json& j, const std::string& where, const char* key, std::string& x, bool) {
  x = string(j, where, key);
}
template <class M>
void read_value(const json& j, const std::string& where, const char* key, M& x, bool) {
  x = M::FromJson(j.at(key), join(where, key));
}

}  // namespace detail

// Every field of o under its key.
template <class T>
json fields_to_json(const T& o) {
  json j = json::object();
  std::apply([&](const auto&... f) { ((j[f.key] = detail::value_to_json(o.*(f.member), f.nullable)), ...); },
             T::Fields());
  return j;
}

// The keys of j over o's fields (absent keys keep o's values); InputError for a key not in
// the list or a value of the wrong kind, naming where.key.
template <class T>
void fields_from_json(const json& j, const std::string& where, T& o) {
  require_object(j, where);
  const auto fields = T::Fields();
  for (const auto& [key, value] : j.items()) {
    bool known = false;
    std::apply([&](const auto&... f) { ((known = known || key == f.key), ...); }, fields);
    if (!known) {
      std::string list;
      std::apply([&](const auto&... f) { ((list += std::string(list.empty() ? "" : ", ") + f.key), ...); },
                 fields);
      throw InputError("unknown field '" + join(where, key) + "' (allowed: " + list + ")");
    }
  }
  std::apply(
      [&](const auto&... f) {
        ((j.contains(f.key) ? detail::read_value(j, where, f.key, o.*(f.member), f.nullable) : void()), ...);
      },
      fields);
}

}  // namespace fizzy::json_fields
