// common/io.hpp: an atomic write leaves either the old file or the new one (never a .tmp or
// half a file), writes through a symlink, and refuses a bad path in one line of the right
// kind (InputError: the user's path; std::runtime_error: the disk).
#include <catch2/catch.hpp>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "common/error.hpp"
#include "common/io.hpp"
#include "tests/scratch.hpp"

using namespace fizzy;
namespace fs = std::filesystem;

TEST_CASE("write_file_atomic: the new text or the old one, never a temporary", "[common][io]") {
  test::ScratchDir s("io_atomic");
  const fs::path f = s.dir / "out.json";
  write_text_atomic(f, "first\n");
  CHECK(test::slurp(f) == "first\n");
  // A writer that fails half-way leaves the old file and no .tmp.
  CHECK_THROWS_WITH(write_file_atomic(f,
                                      [](std::ostream& o) {
                                        o << "half";
                                        throw std::runtime_error("writer failed");
                                      }),
                    "writer failed");
  CHECK(test::slurp(f) == "first\n");
  CHECK_FALSE(fs::exists(s.dir / "out.json.tmp"));
  write_json_atomic(f, nlohmann::json{{"a", 1}});
  CHECK(test::slurp(f) == "{\n  \"a\": 1\n}\n");
  CHECK(read_text_file(f) == test::slurp(f));
}

TEST_CASE("write_file_atomic writes through a symlink and keeps the link", "[common][io]") {
  test::ScratchDir s("io_link");
  fs::create_directories(s.dir / "real");
  fs::create_symlink("real/target.txt", s.dir / "link.txt");
  write_text_atomic(s.dir / "link.txt", "through\n");
  CHECK(fs::is_symlink(fs::symlink_status(s.dir / "link.txt")));
  CHECK(test::slurp(s.dir / "real" / "target.txt") == "through\n");
  CHECK(resolve_output_path(s.dir / "link.txt") == s.dir / "real/target.txt");
}

TEST_CASE("bad output paths are one-line InputErrors naming the path and the reason", "[common][io]") {
  test::ScratchDir s("io_bad");
  write_text_atomic(s.dir / "afile", "x");
  CHECK_THROWS_WITH(write_text_atomic(s.dir / "afile" / "out.txt", "y"),
                    Catch::Contains("'" + (s.dir / "afile").string() + "' is a file, not a folder"));
  CHECK_THROWS_AS(write_text_atomic(s.dir / "afile" / "out.txt", "y"), InputError);
  CHECK_THROWS_WITH(write_text_atomic(s.dir, "y"), Catch::EndsWith("it is a folder"));
  CHECK_THROWS_WITH(write_text_atomic(s.dir / "missing" / "out.txt", "y"), Catch::EndsWith("folder does not exist"));
  CHECK_THROWS_WITH(ensure_output_folder(s.dir / "afile", "--out"),
                    "--out: cannot create folder '" + (s.dir / "afile").string() + "': it is a file");
  ensure_output_folder(s.dir / "new" / "deeper", "--out");
  CHECK(fs::is_directory(s.dir / "new" / "deeper"));
  CHECK_THROWS_AS(read_text_file(s.dir / "nothing.json"), InputError);
  CHECK_THROWS_AS(read_text_file(s.dir), InputError);
}
