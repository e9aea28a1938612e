// File: tsv.h
//
// Tab-separated tables and the labelled-catalogue format `lightbone eval` reads: a header
// row naming the columns, then one model per row. Columns `class` and `model` (a path
// relative to --root) are required; `id` (else the 1-based row number) and `name` (else
// the id) are optional; other columns are ignored.
#ifndef LIGHTBONE_CLIENTS_CLI_TSV_H_
#define LIGHTBONE_CLIENTS_CLI_TSV_H_

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace lightbone::cli {

struct Table {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<size_t> lines;  // 1-based source line of each row, for messages
};

// Splits `text` into lines (LF or CRLF) and fields (TAB). The first non-empty line is the
// header; empty lines are skipped; a row may have fewer fields than the header (the
// missing ones are empty) but not more. InvalidArgument names the line.
absl::StatusOr<Table> ParseTsv(std::string_view text);

struct LabelRow {
  size_t line = 0;     // source line
  std::string id;
  std::string name;
  std::string cls;     // class label; "misc" rows are never queries
  std::string model;   // path relative to the catalogue root
};

// The rows of a labelled catalogue. InvalidArgument for a missing required column, an
// empty class or model, or a duplicated id (each names the line).
absl::StatusOr<std::vector<LabelRow>> ParseLabels(std::string_view text);

}  // namespace lightbone::cli

#endif  // LIGHTBONE_CLIENTS_CLI_TSV_H_
