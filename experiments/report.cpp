#include "experiments/report.hpp"

#include <cstdio>
#include <stdexcept>

#include "common/io.hpp"

namespace fizzy::experiments {

std::string percent(double fraction) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f%%", 100.0 * fraction);
  return b;
}

std::string fixed(double value, int digits) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", digits, value);
  return b;
}

MarkdownTable::MarkdownTable(std::vector<std::string> header) : columns_(header.size()), text_(1, '|') {
  std::string rule(1, '|');
  for (const auto& h : header) {
    text_.append(h.empty() ? "" : " ").append(h).append(" |");
    rule += "---|";
  }
  text_.append("\n").append(rule).append("\n");
}

MarkdownTable& MarkdownTable::row(const std::vector<std::string>& cells) {
  if (cells.size() != columns_) {
    throw std::invalid_argument("MarkdownTable: row of " + std::to_string(cells.size()) + " cells for " +
                                std::to_string(columns_) + " columns");
  }
  text_ += "|";
  for (const auto& c : cells) text_.append(c.empty() ? "" : " ").append(c).append(" |");
  text_ += "\n";
  return *this;
}

std::string MarkdownTable::str() const { return text_; }

void write_report(const std::filesystem::path& dir, const std::string& markdown, const nlohmann::json& report,
                  const std::string& markdown_name, const std::string& json_name) {
  write_json_atomic(dir / json_name, report);
  write_text_atomic(dir / markdown_name, markdown);
}

}  // namespace fizzy::experiments
