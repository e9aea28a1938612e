#include "clients/cli/tsv.h"

#include <map>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace lightbone::cli {

absl::StatusOr<Table> ParseTsv(std::string_view text) {
  Table table;
  size_t line_number = 0;
  bool have_header = false;
  for (absl::string_view line : absl::StrSplit(absl::string_view(text.data(), text.size()), '\n')) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    if (line.empty()) continue;
    std::vector<std::string> fields = absl::StrSplit(line, '\t');
    if (!have_header) {
      table.header = std::move(fields);
      have_header = true;
      continue;
    }
    if (fields.size() > table.header.size()) {
      return absl::InvalidArgumentError(absl::StrCat("line ", line_number, " has ", fields.size(),
                                                     " fields but the header has ",
                                                     table.header.size()));
    }
    fields.resize(table.header.size());
    table.rows.push_back(std::move(fields));
    table.lines.push_back(line_number);
  }
  if (!have_header) return absl::InvalidArgumentError("the table is empty (no header row)");
  return table;
}

absl::StatusOr<std::vector<LabelRow>> ParseLabels(std::string_view text) {
  auto table = ParseTsv(text);
  if (!table.ok()) return table.status();
  std::map<std::string, size_t> column;
  for (size_t i = 0; i < table->header.size(); ++i) column.emplace(table->header[i], i);
  for (const char* required : {"class", "model"}) {
    if (column.count(required) == 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("the header has no '", required, "' column (needs class and model)"));
    }
  }
  const size_t class_col = column["class"];
  const size_t model_col = column["model"];
  const bool has_id = column.count("id") > 0;
  const bool has_name = column.count("name") > 0;
  std::vector<LabelRow> rows;
  absl::flat_hash_map<std::string, size_t> seen;
  for (size_t r = 0; r < table->rows.size(); ++r) {
    const std::vector<std::string>& fields = table->rows[r];
    LabelRow row;
    row.line = table->lines[r];
    row.cls = fields[class_col];
    row.model = fields[model_col];
    row.id = has_id ? fields[column["id"]] : std::to_string(r + 1);
    row.name = has_name ? fields[column["name"]] : std::string();
    if (row.name.empty()) row.name = row.id;
    if (row.cls.empty() || row.model.empty() || row.id.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("line ", row.line, ": empty ",
                       row.cls.empty() ? "class" : row.model.empty() ? "model" : "id"));
    }
    auto [it, inserted] = seen.emplace(row.id, row.line);
    if (!inserted) {
      return absl::InvalidArgumentError(absl::StrCat("line ", row.line, ": id '", row.id,
                                                     "' already used on line ", it->second));
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

}  // namespace lightbone::cli
