// common/field_list.hpp: one field list gives both directions, with the strict readers'
// messages (unknown key naming the allowed ones, a wrong type naming where.key).
#include <catch2/catch.hpp>

#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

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

namespace {
struct Task {
  double limit = 20.0;
};
struct Plain {  // a nested struct with a field list only (no ToJson/FromJson)
  int k = 1;
  bool flag = false;
  static constexpr auto Fields() { return std::tuple{field("k", &Plain::k), field("flag", &Plain::flag)}; }
};
std::string upper(const std::string& s) {
  std::string u = s;
  for (char& c : u) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return u;
}
struct Record {
  std::int64_t steps = 0;
  std::uint64_t seed = 0;
  long episodes = 0;
  std::vector<int> hidden = {64, 64};
  std::array<double, 3> start = {0.5, 1.0, 1.5};
  nlohmann::json info = nlohmann::json::object();
  Task task;
  Plain plain;
  std::string tag = "a";
  double inf = std::numeric_limits<double>::infinity();
  static nlohmann::json tag_to_json(const std::string& t) { return upper(t); }
  static std::string tag_from_json(const nlohmann::json& j, const std::string& where) {
    if (!j.is_string()) throw InputError("'" + where + "' must be a string");
    std::string t = j.get<std::string>();
    for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return t;
  }
  static constexpr auto Fields() {
    using F = Record;
    return std::tuple{field("steps", &F::steps),      field("seed", &F::seed),
                      field("episodes", &F::episodes), field("hidden", &F::hidden),
                      field("start", &F::start),       field("info", &F::info),
                      field("limit_s", &F::task, &Task::limit), field("plain", &F::plain),
                      json_fields::custom("tag", &F::tag, &tag_to_json, &tag_from_json),
                      json_fields::nullable_number("inf", &F::inf)};
  }
};
std::string record_message(const nlohmann::json& j, json_fields::Missing missing = json_fields::Missing::kKeep) {
  try {
    Record r;
    json_fields::fields_from_json(j, "rec", r, missing);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("field lists: wide integers, arrays, raw JSON, a member's member, custom converters", "[common]") {
  Record r;
  r.steps = std::int64_t{1} << 40;
  r.seed = std::numeric_limits<std::uint64_t>::max();
  r.episodes = 17;
  r.hidden = {3};
  r.info = {{"name", "x"}};
  r.task.limit = 12.5;
  r.plain.k = 4;
  r.tag = "ppo";
  const nlohmann::json j = json_fields::fields_to_json(r);
  CHECK(j.dump() ==
        R"({"episodes":17,"hidden":[3],"inf":null,"info":{"name":"x"},"limit_s":12.5,"plain":{"flag":false,"k":4},)"
        R"("seed":18446744073709551615,"start":[0.5,1.0,1.5],"steps":1099511627776,"tag":"PPO"})");
  Record back;
  json_fields::fields_from_json(j, "rec", back, json_fields::Missing::kRefuse);
  CHECK(json_fields::fields_to_json(back).dump() == j.dump());
  CHECK(back.seed == r.seed);
  CHECK(back.tag == "ppo");
  CHECK(std::isnan(back.inf));  // not finite is written as null, read back as "not set"
  CHECK(back.task.limit == 12.5);
  // A whole number written as a double still reads; fractions and out-of-range values do not.
  json_fields::fields_from_json(nlohmann::json::parse(R"({"steps": 4096.0})"), "rec", back);
  CHECK(back.steps == 4096);
  CHECK(record_message({{"steps", 2.5}}) == "'rec.steps' must be a whole number");
  CHECK(record_message({{"seed", -1}}) == "'rec.seed' must be >= 0");
  CHECK(record_message({{"steps", 1e30}}).rfind("'rec.steps' is out of range", 0) == 0);
  CHECK(record_message({{"seed", 1e30}}).rfind("'rec.seed' is out of range", 0) == 0);
  CHECK(record_message({{"hidden", {1, 2.5}}}) == "'rec.hidden' must be an array of integers");
  CHECK(record_message({{"start", {1, 2}}}) == "'rec.start' must be an array of 3 numbers");
  CHECK(record_message({{"limit_s", "long"}}) == "'rec.limit_s' must be a number");
  CHECK(record_message({{"tag", 3}}) == "'rec.tag' must be a string");
  CHECK(record_message({{"plain", {{"k", 1.5}}}}) == "'rec.plain.k' must be a whole number");
}

TEST_CASE("field lists: Missing::kRefuse wants every field, nested ones too; Unknown::kIgnore", "[common]") {
  nlohmann::json j = json_fields::fields_to_json(Record{});
  CHECK(record_message(j, json_fields::Missing::kRefuse).empty());
  j.erase("limit_s");
  CHECK(record_message(j, json_fields::Missing::kRefuse) == "missing field 'rec.limit_s'");
  CHECK(record_message(j).empty());  // over the defaults, absent is fine
  j = json_fields::fields_to_json(Record{});
  j["plain"].erase("flag");
  CHECK(record_message(j, json_fields::Missing::kRefuse) == "missing field 'rec.plain.flag'");
  j = json_fields::fields_to_json(Record{});
  j["threads"] = 2;  // e.g. a run's settings beside the record in the same file
  CHECK(record_message(j).rfind("unknown field 'rec.threads' (allowed: steps, seed, episodes, hidden,", 0) == 0);
  Record r;
  json_fields::fields_from_json(j, "rec", r, json_fields::Missing::kRefuse, json_fields::Unknown::kIgnore);
  CHECK(json_fields::fields_to_json(r) == json_fields::fields_to_json(Record{}));
}

namespace {
struct Series {  // a profile's grid and values: vectors of any length, empty included
  std::vector<double> values = {0.1, 0.2};
  std::vector<double> empty;
  static constexpr auto Fields() {
    return std::tuple{field("values", &Series::values), field("empty", &Series::empty)};
  }
};
std::string series_message(const nlohmann::json& j) {
  try {
    Series s;
    json_fields::fields_from_json(j, "series", s);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("field lists: std::vector<double> of any length, exact round trip, each element checked", "[common]") {
  Series s;
  s.values = {0.1, 1.0 / 3.0, -2.5e-300, 7.0};
  const nlohmann::json j = json_fields::fields_to_json(s);
  CHECK(j.dump() == R"({"empty":[],"values":[0.1,0.3333333333333333,-2.5e-300,7.0]})");
  Series back;
  back.empty = {9.0};  // read over: the file's empty array wins
  json_fields::fields_from_json(j, "series", back, json_fields::Missing::kRefuse);
  CHECK(back.values == s.values);  // bit for bit (JSON doubles print round-trip exact)
  CHECK(back.empty.empty());
  json_fields::fields_from_json(nlohmann::json::parse(R"({"values": [1, 2]})"), "series", back);
  CHECK(back.values == std::vector<double>{1.0, 2.0});  // integers in the file read as numbers
  CHECK(series_message({{"values", 3.0}}) == "'series.values' must be an array of numbers");
  CHECK(series_message({{"values", {1.0, "x"}}}) == "'series.values[1]' must be a number");
  CHECK(series_message(nlohmann::json::parse(R"({"values": [1.0, null]})")) == "'series.values[1]' must be a number");
}
