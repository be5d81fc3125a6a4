#pragma once

// Private to rgbdhand_io: the one CSV splitter the manifest readers share.

#include <sstream>
#include <string>
#include <vector>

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

}  // namespace rgbdhand::internal
