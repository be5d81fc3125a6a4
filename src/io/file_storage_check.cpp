#include "io/file_storage_check.h"

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace rgbdhand::internal {

namespace {

std::string At(size_t line) { return "line " + std::to_string(line) + ": "; }

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

/// Length of the UTF-8 sequence at s[i] (1..4), or 0 when it is not well formed (overlong forms,
/// surrogates and values over U+10FFFF included).
size_t Utf8Length(std::string_view s, size_t i) {
  const auto b = [&](size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char c = b(0);
  if (c < 0x80) return 1;
  size_t n = 0;
  unsigned lo = 0x80, hi = 0xBF;
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (b(1) < lo || b(1) > hi) return 0;
  for (size_t k = 2; k < n; ++k) {
    if (b(k) < 0x80 || b(k) > 0xBF) return 0;
  }
  return n;
}

/// Scans one line's flow content from `from`, updating the bracket depth; false with `problem` on
/// an unterminated quote or a closing bracket without an opening one.
bool ScanFlow(std::string_view line, size_t from, int& depth, std::string& problem) {
  for (size_t i = from; i < line.size(); ++i) {
    const char c = line[i];
    if (c == '"' || c == '\'') {
      const size_t end = line.find(c, i + 1);
      if (end == std::string_view::npos) {
        problem = "a quoted string that does not end on its line";
        return false;
      }
      i = end;
    } else if (c == '[' || c == '{') {
      ++depth;
    } else if (c == ']' || c == '}') {
      if (--depth < 0) {
        problem = "a closing bracket without an opening one";
        return false;
      }
    } else if (c == '#' && (i == 0 || line[i - 1] == ' ')) {
      return true;  // a comment ends the line
    }
  }
  return true;
}

bool IsKeyChar(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_' || c == '-' ||
         c == '.';
}

/// A scalar, quoted string, tag or flow collection after "key:" or "- "; sets `opens` when the
/// value continues on deeper lines (a tag alone) and `depth` when a flow collection stays open.
std::string CheckValue(std::string_view v, bool& opens, int& depth) {
  if (v.front() == '[' || v.front() == '{') {
    std::string problem;
    if (!ScanFlow(v, 0, depth, problem)) return problem;
    return "";
  }
  if (v.front() == '"' || v.front() == '\'') {
    const size_t end = v.find(v.front(), 1);
    if (end == std::string_view::npos) return "a quoted string that does not end on its line";
    if (!Trim(v.substr(end + 1)).empty()) return "text after a quoted string";
    return "";
  }
  if (v.substr(0, 2) == "!!") {
    for (char c : v.substr(2)) {
      if (!IsKeyChar(c)) return "a tag must stand alone on its line";
    }
    opens = true;
    return "";
  }
  const char c = v.front();
  const bool number_start = (c == '-' || c == '.' || c == '+') && v.size() > 1;
  if (std::string_view("-?:,[]{}#&*!|>%@`").find(c) != std::string_view::npos && !number_start) {
    return std::string("a value may not start with '") + c + "' (block scalars, anchors, aliases are not read)";
  }
  if (v.find(": ") != std::string_view::npos || v.back() == ':') return "a second 'key:' on one line";
  return "";
}

/// Keys whose value cv::FileStorage and cv::ml use to size an allocation before reading the data
/// (a matrix's rows and cols, a model's counts): each must be a whole number no larger than the
/// file, since every element needs at least a character.
bool IsCountKey(std::string_view key) {
  static constexpr std::string_view kKeys[] = {"rows",          "cols",          "sv_total",     "sv_count",
                                               "var_count",     "var_all",       "class_count",  "ord_var_count",
                                               "cat_var_count", "ntrees",        "nactive_vars", "max_categories",
                                               "layer_sizes",   "sizes"};
  for (std::string_view k : kKeys) {
    if (key == k) return true;
  }
  return false;
}

std::string CountProblem(std::string_view key, std::string_view value, size_t limit) {
  if (value.empty() || value.size() > 12) return "'" + std::string(key) + "' must be a whole number";
  uint64_t v = 0;
  for (char c : value) {
    if (c < '0' || c > '9') return "'" + std::string(key) + "' must be a whole number (got '" + std::string(value) + "')";
    v = v * 10 + static_cast<uint64_t>(c - '0');
  }
  if (v > limit) {
    return "'" + std::string(key) + "' is " + std::to_string(v) + ", more elements than the file has characters";
  }
  return "";
}

std::string JsonCountProblem(const nlohmann::json& j, size_t limit) {
  if (j.is_object()) {
    for (const auto& [key, value] : j.items()) {
      if (IsCountKey(key)) {
        if (!value.is_number_unsigned() || value.get<uint64_t>() > limit) {
          return "'" + key + "' must be a whole number no larger than the file";
        }
      } else if (std::string p = JsonCountProblem(value, limit); !p.empty()) {
        return p;
      }
    }
  } else if (j.is_array()) {
    for (const auto& value : j) {
      if (std::string p = JsonCountProblem(value, limit); !p.empty()) return p;
    }
  }
  return "";
}

}  // namespace

std::string TextProblem(std::string_view text) {
  size_t line = 1;
  int depth = 0;
  for (size_t i = 0; i < text.size();) {
    const unsigned char c = static_cast<unsigned char>(text[i]);
    if (c == '\n') ++line;
    if (c < 0x20 && c != '\n' && c != '\r' && c != '\t') return At(line) + "a control character (not text)";
    if (c == 0x7F) return At(line) + "a control character (not text)";
    if (c == '[' || c == '{') {
      if (++depth > kMaxYamlNesting) return At(line) + "nested deeper than " + std::to_string(kMaxYamlNesting) + " levels";
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;
    }
    const size_t n = Utf8Length(text, i);
    if (n == 0) return At(line) + "not valid UTF-8";
    i += n;
  }
  return "";
}

std::string OpenCvYamlProblem(std::string_view text) {
  std::vector<int> levels{0};  // indentation of the open blocks, innermost last
  bool opens = false;          // the previous line opened a block: the next must be indented deeper
  int depth = 0;               // open flow brackets carried over from earlier lines
  size_t line_no = 0;
  bool first = true;
  for (size_t pos = 0; pos <= text.size();) {
    size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view line = text.substr(pos, end - pos);
    pos = end + 1;
    ++line_no;
    if (depth > 0) {  // a flow collection continues
      std::string problem;
      if (!ScanFlow(line, 0, depth, problem)) return At(line_no) + problem;
      continue;
    }
    size_t indent = 0;
    while (indent < line.size() && line[indent] == ' ') ++indent;
    std::string_view content = Trim(line.substr(indent));
    if (content.empty() || content.front() == '#') continue;
    if (indent < line.size() && line[indent] == '\t') return At(line_no) + "a tab in the indentation";
    if (indent == 0 && (content.substr(0, 5) == "%YAML" || content == "---")) {
      if (content.substr(0, 5) == "%YAML" && !first) return At(line_no) + "a %YAML directive after the start";
      first = false;
      continue;
    }
    first = false;
    // Drop a trailing comment (outside quotes).
    for (size_t i = 0, q = 0; i < content.size(); ++i) {
      if ((content[i] == '"' || content[i] == '\'') && q == 0) {
        q = content[i];
      } else if (q != 0 && content[i] == static_cast<char>(q)) {
        q = 0;
      } else if (q == 0 && content[i] == '#' && i > 0 && content[i - 1] == ' ') {
        content = Trim(content.substr(0, i));
        break;
      }
    }
    const int col = static_cast<int>(indent);
    if (opens && col > levels.back()) {
      levels.push_back(col);
      opens = false;
    } else {
      opens = false;  // "key:" with nothing below it: an empty value
      while (levels.size() > 1 && levels.back() > col) levels.pop_back();
      if (levels.back() != col) return At(line_no) + "inconsistent indentation";
    }
    // "- item": the item may itself start a map, whose keys then sit at the item's column.
    if (content.front() == '-' && (content.size() == 1 || content[1] == ' ')) {
      const std::string_view rest = Trim(content.substr(1));
      if (rest.empty()) {
        opens = true;
        continue;
      }
      const size_t rest_col = indent + static_cast<size_t>(content.size() - rest.size());
      const size_t colon = rest.find(": ");
      const bool is_map = rest.front() != '[' && rest.front() != '{' && rest.front() != '"' &&
                          (colon != std::string_view::npos || rest.back() == ':');
      if (!is_map) {
        if (std::string p = CheckValue(rest, opens, depth); !p.empty()) return At(line_no) + p;
        continue;
      }
      levels.push_back(static_cast<int>(rest_col));
      content = rest;
    }
    // "key: value" or "key:".
    size_t colon = std::string_view::npos;
    if (content.front() == '"') {
      const size_t q = content.find('"', 1);
      if (q != std::string_view::npos && q + 1 < content.size() && content[q + 1] == ':') colon = q + 1;
    } else {
      // A key starts with a letter, digit or '_' ("-:" or "...:" sent cv::FileStorage into a loop).
      size_t k = 0;
      if (content.front() != '-' && content.front() != '.') {
        while (k < content.size() && IsKeyChar(content[k])) ++k;
      }
      if (k > 0 && k < content.size() && content[k] == ':') colon = k;
    }
    if (colon == std::string_view::npos || (colon + 1 < content.size() && content[colon + 1] != ' ')) {
      return At(line_no) + "expected 'key: value' (a key of letters, digits, '_', '-', '.')";
    }
    const std::string_view value = Trim(content.substr(colon + 1));
    if (value.empty()) {
      opens = true;
      continue;
    }
    if (const std::string_view key = content.substr(0, colon); IsCountKey(key)) {
      if (std::string p = CountProblem(key, value, text.size()); !p.empty()) return At(line_no) + p;
    }
    if (value.substr(0, 2) == "!!" && value != "!!opencv-matrix") {
      return At(line_no) + "the tag " + std::string(value) + " is not read (only !!opencv-matrix)";
    }
    if (std::string p = CheckValue(value, opens, depth); !p.empty()) return At(line_no) + p;
  }
  if (depth > 0) return "a bracket that is never closed";
  return "";
}

std::string FileStorageTextProblem(std::string_view text) {
  for (const std::string_view marker : {std::string_view("!!binary"), std::string_view("$base64$")}) {
    if (const size_t at = text.find(marker); at != std::string_view::npos) {
      size_t line = 1;
      for (size_t i = 0; i < at; ++i) line += text[i] == '\n';
      return At(line) + "base64-encoded data (" + std::string(marker) +
             ") is not read, because OpenCV's decoder can hang on it; save the file again with this version";
    }
  }
  if (std::string problem = TextProblem(text); !problem.empty()) return problem;
  const std::string_view body = Trim(text);
  if (!body.empty() && body.front() == '{') {
    const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return "not valid JSON";
    return JsonCountProblem(j, text.size());
  }
  return OpenCvYamlProblem(text);
}

}  // namespace rgbdhand::internal
