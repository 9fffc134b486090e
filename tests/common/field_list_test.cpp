// common/field_list.hpp: one field list gives both directions, with the strict readers'
// messages (unknown key naming the allowed ones, a wrong type naming where.key).
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "common/error.hpp"
#include "common/field_list.hpp"

using namespace fizzy;
using json_fields::field;

namespace {
struct Inner {
  double a = 1.5;
  static constexpr auto Fields() { return std::tuple{field("a", &Inner::a)}; }
  nlohmann::json ToJson() const { return json_fields::fields_to_json(*this); }
  static Inner FromJson(const nlohmann::json& j, const std::string& where) {
    Inner i;
    json_fields::fields_from_json(j, where, i);
    return i;
  }
};
struct Outer {
  int n = 3;
  double x = 0.25;
  double maybe = std::nan("");  // null when not set
  bool on = true;
  std::string name = "mlp";
  Inner inner;
  static constexpr auto Fields() {
    using F = Outer;
    return std::tuple{field("n", &F::n),       field("x", &F::x), json_fields::nullable_number("maybe", &F::maybe),
                      field("on", &F::on),     field("name", &F::name), field("inner", &F::inner)};
  }
};

std::string message_of(const nlohmann::json& j) {
  try {
    Outer o;
    json_fields::fields_from_json(j, "outer", o);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("fields_to_json writes every field, nested and null ones included", "[common]") {
  const nlohmann::json j = json_fields::fields_to_json(Outer{});
  CHECK(j == nlohmann::json::parse(R"({"n": 3, "x": 0.25, "maybe": null, "on": true, "name": "mlp",
                                       "inner": {"a": 1.5}})"));
}

TEST_CASE("fields_from_json reads the present keys over the defaults and round-trips", "[common]") {
  Outer o;
  json_fields::fields_from_json(nlohmann::json::parse(R"({"n": 7, "maybe": -2.0, "inner": {"a": 4}})"), "outer", o);
  CHECK(o.n == 7);
  CHECK(o.maybe == -2.0);
  CHECK(o.inner.a == 4.0);
  CHECK(o.x == 0.25);      // absent: the default stays
  CHECK(o.name == "mlp");
  Outer back;
  json_fields::fields_from_json(json_fields::fields_to_json(o), "outer", back);
  CHECK(json_fields::fields_to_json(back) == json_fields::fields_to_json(o));
  json_fields::fields_from_json(nlohmann::json::parse(R"({"maybe": null})"), "outer", back);
  CHECK(std::isnan(back.maybe));
}

TEST_CASE("fields_from_json refuses unknown keys and wrong kinds naming the field", "[common]") {
  CHECK(message_of({{"m", 1}}) == "unknown field 'outer.m' (allowed: n, x, maybe, on, name, inner)");
  CHECK(message_of({{"inner", {{"b", 1}}}}) == "unknown field 'outer.inner.b' (allowed: a)");
  CHECK(message_of({{"x", "big"}}) == "'outer.x' must be a number");
  CHECK(message_of({{"on", 1}}) == "'outer.on' must be true or false");
  CHECK(message_of({{"name", 2}}) == "'outer.name' must be a string");
  CHECK(message_of({{"maybe", "none"}}) == "'outer.maybe' must be a number");
  CHECK(message_of(nlohmann::json::array()) == "'outer' must be a JSON object");
}
