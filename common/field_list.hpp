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
// field ("ppo.gamma"). With Missing::kRefuse every field must be present (records such as a
// run summary, which a reader must find whole). (Hand-written because nlohmann's
// NLOHMANN_DEFINE_TYPE_* macros neither refuse unknown keys nor name the field in their
// errors.) The caller still runs the struct's IsValid, so range rules stay where they are.
//
// Field kinds:
//   field(key, &T::m)            m a double, int, bool, std::string, another integer type
//                                (whole numbers in its range), std::vector<int>,
//                                std::vector<double> (finite numbers, any length),
//                                std::array<double, N>, nlohmann::json (kept as it is), or a
//                                nested struct (its ToJson() and FromJson(j, where) when it
//                                has them, else its Fields());
//   field(key, &T::a, &A::m)     a member of a member, under one key of T's object (a record
//                                that flattens a nested option, e.g. "time_limit_s" for
//                                task.time_limit);
//   nullable_number(key, &T::m)  a double that is written as JSON null when not finite (JSON
//                                has no NaN) and read back from null as NaN ("not set");
//   custom(key, &T::m, write, read)  a member with its own converters (a Design through
//                                design_to_json / design_from_json).
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <tuple>
#include <type_traits>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/json_fields.hpp"

namespace fizzy::json_fields {

// Whether fields_from_json accepts an object without some of the fields, and with keys
// that are not fields.
enum class Missing {
  kKeep,    // absent keys keep the struct's values (options over defaults)
  kRefuse,  // every field must be present ("missing field 'where.key'")
};
enum class Unknown {
  kRefuse,  // "unknown field 'where.key' (allowed: ...)": a typo in an options file
  kIgnore,  // other keys are someone else's (a summary file that also records the run's settings)
};

template <class T>
json fields_to_json(const T& o);
template <class T>
void fields_from_json(const json& j, const std::string& where, T& o, Missing missing = Missing::kKeep,
                      Unknown unknown = Unknown::kRefuse);

namespace detail {

template <class M>
struct is_std_array : std::false_type {};
template <std::size_t N>
struct is_std_array<std::array<double, N>> : std::true_type {};

// Integer fields other than int (std::int64_t step counts, std::uint64_t seeds): a whole
// number inside M's range, so 2.5 or 1e30 is refused instead of truncated or wrapped.
template <class M>
M integer_value(const json& v, const std::string& name) {
  if (v.is_number_integer()) {
    if constexpr (std::is_unsigned_v<M>) {
      if (v.is_number_unsigned()) {
        if (v.get<std::uint64_t>() <= std::numeric_limits<M>::max()) return v.get<M>();
      } else if (v.get<std::int64_t>() < 0) {
        throw InputError("'" + name + "' must be >= 0");
      } else {
        return static_cast<M>(v.get<std::int64_t>());
      }
    } else {
      if (!v.is_number_unsigned() || v.get<std::uint64_t>() <= static_cast<std::uint64_t>(std::numeric_limits<M>::max())) {
        const std::int64_t x = v.get<std::int64_t>();
        if (x >= std::numeric_limits<M>::min() && x <= std::numeric_limits<M>::max()) return static_cast<M>(x);
      }
    }
    throw InputError("'" + name + "' is out of range (at most " + std::to_string(std::numeric_limits<M>::max()) +
                     " in magnitude)");
  }
  const double x = as_number(v, name);
  if (x != std::floor(x)) throw InputError("'" + name + "' must be a whole number");
  if constexpr (std::is_unsigned_v<M>) {
    if (x < 0) throw InputError("'" + name + "' must be >= 0");
  }
  // 2^63 and 2^64 are exact doubles; a double at or above M's max + 1 does not fit.
  const double lo = static_cast<double>(std::numeric_limits<M>::min());
  const double hi = std::ldexp(1.0, std::numeric_limits<M>::digits);
  if (x < lo || x >= hi) {
    throw InputError("'" + name + "' is out of range (at most " + std::to_string(std::numeric_limits<M>::max()) +
                     " in magnitude)");
  }
  return static_cast<M>(x);
}

template <class M>
json value_to_json(const M& x, bool nullable) {
  if constexpr (std::is_same_v<M, double>) {
    return nullable && !std::isfinite(x) ? json(nullptr) : json(x);
  } else if constexpr (requires { x.ToJson(); }) {
    return x.ToJson();
  } else if constexpr (requires { M::Fields(); }) {
    return fields_to_json(x);
  } else {
    return json(x);
  }
}

template <class M>
void read_value(const json& j, const std::string& where, const char* key, M& x, bool nullable, Missing missing) {
  const std::string name = join(where, key);
  if constexpr (std::is_same_v<M, double>) {
    if (nullable && j.at(key).is_null()) {
      x = std::numeric_limits<double>::quiet_NaN();
    } else {
      x = number(j, where, key);
    }
  } else if constexpr (std::is_same_v<M, int> || std::is_same_v<M, bool>) {
    optional_into(j, where, key, x);
  } else if constexpr (std::is_integral_v<M>) {
    x = integer_value<M>(j.at(key), name);
  } else if constexpr (std::is_same_v<M, std::string>) {
    x = string(j, where, key);
  } else if constexpr (std::is_same_v<M, std::vector<int>>) {
    const json& v = j.at(key);
    if (!v.is_array()) throw InputError("'" + name + "' must be an array of integers");
    std::vector<int> out;
    for (const json& e : v) {
      if (!e.is_number_integer()) throw InputError("'" + name + "' must be an array of integers");
      out.push_back(e.get<int>());
    }
    x = std::move(out);
  } else if constexpr (std::is_same_v<M, std::vector<double>>) {
    const json& v = j.at(key);
    if (!v.is_array()) throw InputError("'" + name + "' must be an array of numbers");
    std::vector<double> out;
    out.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) out.push_back(as_number(v[i], name + "[" + std::to_string(i) + "]"));
    x = std::move(out);
  } else if constexpr (is_std_array<M>::value) {
    const std::vector<double> v = number_array(j, where, key, x.size());
    for (std::size_t i = 0; i < x.size(); ++i) x[i] = v[i];
  } else if constexpr (std::is_same_v<M, json>) {
    x = j.at(key);
  } else if constexpr (requires { M::FromJson(j, name); }) {
    x = M::FromJson(j.at(key), name);  // its own reader, with its IsValid
  } else {
    fields_from_json(j.at(key), name, x, missing);  // a record's nested fields are required as its own
  }
}

}  // namespace detail

template <class T, class M>
struct Field {
  const char* key;
  M T::*member;
  bool nullable = false;  // a double written as null when not finite, and read back from null
  json write(const T& o) const { return detail::value_to_json(o.*member, nullable); }
  void read(const json& j, const std::string& where, T& o, Missing missing) const {
    detail::read_value(j, where, key, o.*member, nullable, missing);
  }
};

template <class T, class A, class M>
struct NestedField {
  const char* key;
  A T::*outer;
  M A::*inner;
  json write(const T& o) const { return detail::value_to_json((o.*outer).*inner, false); }
  void read(const json& j, const std::string& where, T& o, Missing missing) const {
    detail::read_value(j, where, key, (o.*outer).*inner, false, missing);
  }
};

template <class T, class M>
struct CustomField {
  const char* key;
  M T::*member;
  json (*to)(const M&);
  M (*from)(const json&, const std::string& where);
  json write(const T& o) const { return to(o.*member); }
  void read(const json& j, const std::string& where, T& o, Missing) const {
    o.*member = from(j.at(key), join(where, key));
  }
};

template <class T, class M>
constexpr Field<T, M> field(const char* key, M T::*member) {
  return {key, member};
}
template <class T, class A, class M>
constexpr NestedField<T, A, M> field(const char* key, A T::*outer, M A::*inner) {
  return {key, outer, inner};
}
template <class T>
constexpr Field<T, double> nullable_number(const char* key, double T::*member) {
  return {key, member, true};
}
template <class T, class M>
constexpr CustomField<T, M> custom(const char* key, M T::*member, json (*to)(const M&),
                                   M (*from)(const json&, const std::string&)) {
  return {key, member, to, from};
}

// The keys of T's field list, comma-separated (for messages).
template <class T>
std::string field_names() {
  std::string list;
  std::apply([&](const auto&... f) { ((list += std::string(list.empty() ? "" : ", ") + f.key), ...); },
             T::Fields());
  return list;
}

// Every field of o under its key.
template <class T>
json fields_to_json(const T& o) {
  json j = json::object();
  std::apply([&](const auto&... f) { ((j[f.key] = f.write(o)), ...); }, T::Fields());
  return j;
}

// The keys of j over o's fields (absent keys keep o's values, or are refused with
// Missing::kRefuse); InputError for a key not in the list (unless Unknown::kIgnore) or a
// value of the wrong kind, naming where.key.
template <class T>
void fields_from_json(const json& j, const std::string& where, T& o, Missing missing, Unknown unknown) {
  require_object(j, where);
  const auto fields = T::Fields();
  for (const auto& [key, value] : j.items()) {
    if (unknown == Unknown::kIgnore) break;
    bool known = false;
    std::apply([&](const auto&... f) { ((known = known || key == f.key), ...); }, fields);
    if (!known) throw InputError("unknown field '" + join(where, key) + "' (allowed: " + field_names<T>() + ")");
  }
  const auto read = [&](const auto& f) {
    if (j.contains(f.key)) {
      f.read(j, where, o, missing);
    } else if (missing == Missing::kRefuse) {
      throw InputError("missing field '" + join(where, f.key) + "'");
    }
  };
  std::apply([&](const auto&... f) { (read(f), ...); }, fields);
}

}  // namespace fizzy::json_fields
