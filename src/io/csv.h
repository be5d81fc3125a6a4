#pragma once

// Private to rgbdhand_io: the CSV reading the manifest readers share.

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "rgbdhand/image_io.h"

namespace rgbdhand::internal {

/// Splits one CSV line at commas (no quoting: manifests hold plain paths and labels); a trailing
/// comma gives a last empty cell.
inline std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.push_back("");
  return cells;
}

struct CsvRow {
  int line = 0;                    ///< 1-based line number in the file.
  std::string text;                ///< The line (without its line ending), for messages.
  std::vector<std::string> cells;
};

/// The non-empty lines of a CSV file, Windows line endings removed, split at commas; the first row
/// is the header. \throws IoError when the file is missing or unreadable.
inline std::vector<CsvRow> ReadCsvRows(const std::filesystem::path& path) {
  std::stringstream in(ReadTextFile(path));
  std::vector<CsvRow> rows;
  int line_no = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    rows.push_back({line_no, line, SplitCsvLine(line)});
  }
  return rows;
}

}  // namespace rgbdhand::internal
