#pragma once
// The toolkit's one JSON reader. Every JSON file fizzy reads (simulation cases, designs,
// trainer options, policy files, checkpoints, stage records) goes through read_json_file or
// parse_json_text, so one policy holds everywhere:
//   * size: at most kJsonMaxBytes bytes (read with a bound, so /dev/zero or a huge file
//     is refused without exhausting memory);
//   * depth: at most kJsonMaxDepth nested arrays/objects (nlohmann's parser is iterative,
//     but copying, dumping and comparing a json value recurse, so a 100,000-deep document
//     would overflow the stack later, far from the read);
//   * syntax: strict RFC 8259 (no comments, no trailing commas), valid UTF-8, no duplicate
//     keys in one object (nlohmann would silently keep the last one), no number outside the
//     double range (1e999: the only way JSON text spells a non-finite number).
// Any violation is an InputError whose one-line message names the file and the rule:
// `fizzy` prints it and exits 2. Field-level rules (types, ranges, unknown keys) are
// json_fields.hpp's job on the parsed value.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <unordered_set>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/error.hpp"

namespace fizzy {

// Deepest nesting of arrays and objects accepted. The deepest file fizzy writes (a
// checkpoint: trainer -> network -> layer -> matrix rows) is under 10 levels deep.
inline constexpr int kJsonMaxDepth = 64;
// Largest JSON file accepted: 1 GiB. A PPO/SAC checkpoint with the paper's networks is a few
// MB and a 1e6-entry torque profile ~30 MB; the bound only keeps a wrong file (a disk image,
// /dev/zero) from exhausting memory.
inline constexpr std::uintmax_t kJsonMaxBytes = std::uintmax_t{1} << 30;

namespace json_reader_detail {

// nlohmann's messages start with "[json.exception.parse_error.101] "; the bracket names the
// library's internals, not the user's mistake.
inline std::string strip_library_prefix(std::string what) {
  if (!what.empty() && what.front() == '[') {
    const auto close = what.find("] ");
    if (close != std::string::npos) what.erase(0, close + 2);
  }
  for (char& c : what) {
    if (c == '\n' || c == '\r') c = ' ';
  }
  return what;
}

// SAX handler building the DOM, with the depth and duplicate-key rules. Hand-written
// (rather than nlohmann's parser callback) because the callback cannot see the enclosing
// object, so it cannot detect a repeated key.
class StrictDomBuilder : public nlohmann::json_sax<nlohmann::json> {
 public:
  using json = nlohmann::json;
  StrictDomBuilder(json& root, std::string source) : root_(root), source_(std::move(source)) {}

  bool null() override { return put(json(nullptr)); }
  bool boolean(bool v) override { return put(json(v)); }
  bool number_integer(number_integer_t v) override { return put(json(v)); }
  bool number_unsigned(number_unsigned_t v) override { return put(json(v)); }
  bool number_float(number_float_t v, const string_t&) override { return put(json(v)); }
  bool string(string_t& v) override { return put(json(std::move(v))); }
  bool binary(binary_t&) override { fail("holds binary data, which JSON text cannot"); }
  bool start_object(std::size_t) override { return open(json::object()); }
  bool key(string_t& k) override {
    Frame& f = stack_.back();
    if (!f.keys.insert(k).second) fail("repeats the key '" + k + "' in one object");
    key_ = std::move(k);
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(json::array()); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string&,
                   const nlohmann::detail::exception& e) override {
    const std::string what = strip_library_prefix(e.what());
    if (e.id == 406) fail("holds a non-finite number (outside the double range): " + what);
    fail("is not valid JSON: " + what);
  }

 private:
  struct Frame {
    json* value;
    std::unordered_set<std::string> keys;
  };
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError("'" + source_ + "' " + why);
  }
  // Stores v where the parser is (the root, the next array slot, or the pending key) and
  // returns where it went.
  json* place(json&& v) {
    if (stack_.empty()) {
      root_ = std::move(v);
      return &root_;
    }
    json& parent = *stack_.back().value;
    if (parent.is_array()) {
      parent.push_back(std::move(v));
      return &parent.back();
    }
    json& slot = parent[key_];
    slot = std::move(v);
    return &slot;
  }
  bool put(json&& v) {
    place(std::move(v));
    return true;
  }
  bool open(json&& container) {
    if (static_cast<int>(stack_.size()) >= kJsonMaxDepth) {
      fail("nests arrays/objects deeper than " + std::to_string(kJsonMaxDepth) + " levels");
    }
    json* where = place(std::move(container));
    stack_.push_back({where, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return true;
  }

  json& root_;
  std::string source_;
  std::vector<Frame> stack_;
  std::string key_;
};

}  // namespace json_reader_detail

// Parses JSON text under the policy above; `source` names it in messages (a path, "--options").
inline nlohmann::json parse_json_text(const std::string& text, const std::string& source) {
  if (text.size() > kJsonMaxBytes) {
    throw InputError("'" + source + "' is larger than the " +
                     std::to_string(kJsonMaxBytes >> 20) + " MiB accepted for a JSON file");
  }
  nlohmann::json root;
  json_reader_detail::StrictDomBuilder builder(root, source);
  nlohmann::json::sax_parse(text, &builder, nlohmann::json::input_format_t::json,
                            /*strict=*/true, /*ignore_comments=*/false);
  return root;
}

// Reads a whole file, refusing folders and files larger than `max_bytes` (read with a bound,
// so a device that never ends is refused too).
inline std::string read_text_file_bounded(const std::filesystem::path& path,
                                          std::uintmax_t max_bytes) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError("cannot read '" + path.string() + "': no such file");
  if (fs::is_directory(st)) throw InputError("cannot read '" + path.string() + "': it is a folder");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read '" + path.string() + "': permission denied or unreadable");
  std::string text;
  char chunk[1 << 16];
  while (in) {
    in.read(chunk, sizeof chunk);
    text.append(chunk, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes) {
      throw InputError("cannot read '" + path.string() + "': larger than the " +
                       std::to_string(max_bytes >> 20) + " MiB accepted");
    }
  }
  if (in.bad()) throw InputError("cannot read '" + path.string() + "': read error");
  return text;
}

// Reads and parses a JSON file under the policy above.
inline nlohmann::json read_json_file(const std::filesystem::path& path) {
  return parse_json_text(read_text_file_bounded(path, kJsonMaxBytes), path.string());
}

}  // namespace fizzy
