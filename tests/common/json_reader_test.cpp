// The one JSON reader's policy: depth, size, strict syntax, duplicate keys, non-finite
// numbers; every refusal is one InputError line naming the source.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include <catch2/catch.hpp>

#include "common/json_reader.hpp"

namespace fs = std::filesystem;
using fizzy::InputError;
using fizzy::kJsonMaxDepth;
using fizzy::parse_json_text;

namespace {

std::string nested_arrays(int depth) {
  return std::string(static_cast<std::size_t>(depth), '[') + std::string(static_cast<std::size_t>(depth), ']');
}

// The message of the InputError thrown by f ("" if none).
template <class F>
std::string refusal(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("json reader: builds the same value as nlohmann's parser", "[json]") {
  const std::string text =
      R"({"a": [1, -2, 3.5, true, null, "x\u00e9"], "b": {"c": {"d": []}, "e": {}}, "u": 18446744073709551615})";
  CHECK(parse_json_text(text, "t") == nlohmann::json::parse(text));
  CHECK(parse_json_text("3", "t") == nlohmann::json(3));
  CHECK(parse_json_text("[[1,2],[3,4]]", "t") == nlohmann::json::parse("[[1,2],[3,4]]"));
}

TEST_CASE("json reader: depth is bounded, deep input refused without a crash", "[json]") {
  CHECK_NOTHROW(parse_json_text(nested_arrays(kJsonMaxDepth), "t"));
  const std::string one_more = refusal([&] { parse_json_text(nested_arrays(kJsonMaxDepth + 1), "t"); });
  CHECK(one_more.find("deeper than 64") != std::string::npos);
  // The issue's crash: 100,000 nested objects.
  std::string deep;
  for (int i = 0; i < 100000; ++i) deep += "{\"k\":";
  deep += "1";
  deep += std::string(100000, '}');
  CHECK(refusal([&] { parse_json_text(deep, "--options"); }).find("'--options' nests") == 0);
}

TEST_CASE("json reader: strict syntax, duplicates and overflow are one-line refusals", "[json]") {
  for (const char* bad : {"{\"a\": 1,}", "[1, 2,]", "{\"a\": 1} // c", "/* c */ {}", "{'a': 1}",
                          "{\"a\": NaN}", "{\"a\": Infinity}", "", "{\"a\": 1} {}", "\"\xff\""}) {
    INFO(bad);
    const std::string why = refusal([&] { parse_json_text(bad, "f.json"); });
    CHECK(why.rfind("'f.json' is not valid JSON: ", 0) == 0);
    CHECK(why.find('\n') == std::string::npos);
    CHECK(why.find("json.exception") == std::string::npos);
  }
  CHECK(refusal([] { parse_json_text(R"({"a": 1, "b": {"a": 2}, "a": 3})", "f"); })
            .find("repeats the key 'a'") != std::string::npos);
  CHECK_NOTHROW(parse_json_text(R"({"a": 1, "b": {"a": 2}})", "f"));
  CHECK(refusal([] { parse_json_text("{\"x\": 1e999}", "f"); }).find("outside the double range") !=
        std::string::npos);
  CHECK(refusal([] { parse_json_text("[-1e400]", "f"); }).find("outside the double range") !=
        std::string::npos);
}

TEST_CASE("json reader: files are read with a bound; folders and missing files named", "[json]") {
  const fs::path dir = fs::temp_directory_path() / ("fizzy_json_reader_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "ok.json") << R"({"a": [1, 2]})";
  CHECK(fizzy::read_json_file(dir / "ok.json")["a"][1] == 2);
  CHECK(refusal([&] { fizzy::read_json_file(dir / "missing.json"); }).find("no such file") !=
        std::string::npos);
  CHECK(refusal([&] { fizzy::read_json_file(dir); }).find("it is a folder") != std::string::npos);
  CHECK(refusal([&] { fizzy::read_text_file_bounded(dir / "ok.json", 4); }).find("larger than") !=
        std::string::npos);
  // A device that never ends is refused at the bound, not read into memory forever.
  CHECK(refusal([] { fizzy::read_text_file_bounded("/dev/zero", 1 << 20); }).find("larger than") !=
        std::string::npos);
  fs::remove_all(dir);
}
