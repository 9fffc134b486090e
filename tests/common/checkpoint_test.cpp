#include "common/checkpoint.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <catch2/catch.hpp>

#include "tests/scratch.hpp"

namespace fs = std::filesystem;
using namespace fizzy;

namespace {
struct Scratch : fizzy::test::ScratchDir {
  Scratch() : ScratchDir("ckpt") {}
};
using fizzy::test::slurp;
const checkpoint::Format kFormat{"fizzy-test", 2};
}  // namespace

TEST_CASE("checkpoint: companions and checkpoint are written as one unit", "[common][checkpoint]") {
  Scratch s;
  nlohmann::json ck = {{"format", "fizzy-test"}, {"version", 2}, {"settings", {{"seed", 1}}}, {"state", 5}};
  checkpoint::write_checkpoint(s.dir, ck, {{"progress.csv", "a,b\n1,2\n"}});
  CHECK(slurp(s.dir / "progress.csv") == "a,b\n1,2\n");
  const nlohmann::json back = checkpoint::read_checkpoint(s.dir / "checkpoint.json", kFormat, {"state"});
  CHECK(back.at("state") == 5);
  CHECK(checkpoint::companion_text(back, "progress.csv") == "a,b\n1,2\n");
  CHECK(checkpoint::companion_text(back, "other.csv").empty());
  // A kill between the companion's rename and the checkpoint's, or a damaged companion:
  // the checkpoint restores the companion as it was at the commit point.
  std::ofstream(s.dir / "progress.csv") << "a,b\n1,2\n3,4\n5,";
  checkpoint::restore_files(s.dir, back);
  CHECK(slurp(s.dir / "progress.csv") == "a,b\n1,2\n");
  fs::remove(s.dir / "progress.csv");
  checkpoint::restore_files(s.dir, back);
  CHECK(slurp(s.dir / "progress.csv") == "a,b\n1,2\n");
  for (const auto& entry : fs::directory_iterator(s.dir)) CHECK(entry.path().extension() != ".tmp");
}

TEST_CASE("checkpoint: wrong format, version, damaged text and missing fields are InputErrors", "[common][checkpoint]") {
  Scratch s;
  const fs::path f = s.dir / "checkpoint.json";
  auto refused = [&](const std::string& text, const std::string& says) {
    std::ofstream(f) << text;
    INFO(text);
    CHECK_THROWS_AS(checkpoint::read_checkpoint(f, kFormat, {"state"}), InputError);
    CHECK_THROWS_WITH(checkpoint::read_checkpoint(f, kFormat, {"state"}), Catch::Contains(says));
  };
  refused("{\"format\": \"fizzy-test\", \"version\": 1, \"state\": 1}", "not a fizzy-test checkpoint (version 2)");
  refused("{\"format\": \"other\", \"version\": 2, \"state\": 1}", "not a fizzy-test checkpoint");
  refused("{\"format\": 3, \"version\": 2, \"state\": 1}", "not a fizzy-test checkpoint");
  refused("[1, 2]", "not a fizzy-test checkpoint");
  refused("{\"format\": \"fizzy-test\", \"version\": 2, \"sta", "--resume");
  refused("", "--resume");
  refused("{\"format\": \"fizzy-test\", \"version\": 2}", "lacks 'state'");
  fs::remove(f);
  CHECK_THROWS_WITH(checkpoint::read_checkpoint(f, kFormat, {}), Catch::Contains("holds no checkpoint.json"));
  // A companion name that leaves the folder is refused, not written.
  const nlohmann::json evil = {{"files", {{"../evil.txt", "x"}}}};
  CHECK_THROWS_AS(checkpoint::restore_files(s.dir, evil), InputError);
  CHECK_FALSE(fs::exists(s.dir.parent_path() / "evil.txt"));
  const nlohmann::json not_text = {{"files", {{"p.csv", {{"a", 1}}}}}};
  CHECK_THROWS_AS(checkpoint::restore_files(s.dir, not_text), InputError);
}

TEST_CASE("checkpoint: settings that differ are listed together, readably", "[common][checkpoint]") {
  const nlohmann::json saved = {{"seed", 3}, {"population", 6}, {"algorithm", "cmaes"}, {"old", true}};
  CHECK(checkpoint::settings_diff(saved, saved).empty());
  CHECK_NOTHROW(checkpoint::require_same_settings(saved, saved));
  const nlohmann::json now = {{"seed", 4}, {"population", 6}, {"algorithm", "cmaes"}, {"new", 1}};
  const auto diff = checkpoint::settings_diff(saved, now);
  REQUIRE(diff.size() == 3);
  CHECK(diff[0] == "new 1 (checkpoint: (missing))");
  CHECK(diff[1] == "seed 4 (checkpoint: 3)");
  CHECK(diff[2] == "old (missing) (checkpoint: true)");
  CHECK_THROWS_WITH(checkpoint::require_same_settings(saved, now),
                    "--resume: settings differ from the checkpoint: new 1 (checkpoint: (missing)); seed 4 "
                    "(checkpoint: 3); old (missing) (checkpoint: true)");
}
