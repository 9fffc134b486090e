#include "experiments/report.hpp"

#include <unistd.h>

#include <filesystem>

#include <catch2/catch.hpp>

#include "common/io.hpp"

using namespace fizzy::experiments;

TEST_CASE("report: number formats and Markdown tables", "[experiments][report]") {
  CHECK(percent(0.461) == "46.1%");
  CHECK(percent(1.0) == "100.0%");
  CHECK(fixed(3.14159) == "3.14");
  CHECK(fixed(20.0, 1) == "20.0");
  MarkdownTable t({"", "a", "b"});
  t.row({"x", "1", "2"}).row({"y", "", "4"});
  CHECK(t.str() == "| | a | b |\n|---|---|---|\n| x | 1 | 2 |\n| y | | 4 |\n");
  CHECK_THROWS_AS(t.row({"too", "few"}), std::invalid_argument);
}

TEST_CASE("report: Markdown and JSON are written together", "[experiments][report]") {
  const auto dir = std::filesystem::temp_directory_path() / ("fizzy_report_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  write_report(dir, "# r\n", {{"x", 1}});
  CHECK(fizzy::read_text_file(dir / "REPORT.md") == "# r\n");
  CHECK(fizzy::read_json_file(dir / "report.json") == nlohmann::json{{"x", 1}});
  std::filesystem::remove_all(dir);
}
