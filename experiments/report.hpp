#pragma once
// Report writing for studies and pipelines: every report is a Markdown page for people
// (REPORT.md) and a JSON document holding every number on that page (report.json), written
// together, atomically. Number formats are the ones the tables use everywhere.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace fizzy::experiments {

// 0.461 -> "46.1%"
std::string percent(double fraction);
// fixed(3.14159, 2) -> "3.14"
std::string fixed(double value, int digits = 2);

// A Markdown table built row by row: "| a | b |\n|---|---|\n| 1 | 2 |\n" (an empty cell is "| |").
class MarkdownTable {
 public:
  explicit MarkdownTable(std::vector<std::string> header);
  MarkdownTable& row(const std::vector<std::string>& cells);  // cells.size() == header size
  std::string str() const;

 private:
  std::size_t columns_;
  std::string text_;
};

// Writes dir/<markdown_name> and dir/<json_name> (report.json pretty-printed), each atomically.
void write_report(const std::filesystem::path& dir, const std::string& markdown, const nlohmann::json& report,
                  const std::string& markdown_name = "REPORT.md", const std::string& json_name = "report.json");

}  // namespace fizzy::experiments
