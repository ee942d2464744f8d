#pragma once

// Line-by-line reading of the tab-separated text marker files (TRC, QTM TSV), with line numbers
// for error messages.

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "util/error.h"

namespace yubi::tab_text {

class LineReader {
 public:
  explicit LineReader(const std::string& path) : path_(path), in_(path) {
    if (!in_) throw InputError(path + ": cannot be opened: " + std::strerror(errno));
  }
  // The next line without its line end (\n or \r\n); false at the end of the file.
  bool Next(std::string* line) {
    if (!std::getline(in_, *line)) return false;
    ++line_;
    if (!line->empty() && line->back() == '\r') line->pop_back();
    return true;
  }
  int line() const { return line_; }
  const std::string& path() const { return path_; }
  [[noreturn]] void Fail(const std::string& problem) const {
    throw InputError(path_ + ":" + std::to_string(line_) + ": " + problem);
  }

 private:
  std::string path_;
  std::ifstream in_;
  int line_ = 0;
};

inline std::vector<std::string> Split(std::string_view line, char sep = '\t') {
  std::vector<std::string> out;
  size_t start = 0;
  while (true) {
    const size_t end = line.find(sep, start);
    out.emplace_back(line.substr(start, end == std::string_view::npos ? end : end - start));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return out;
}

inline std::string Trim(std::string_view s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t')) --e;
  return std::string(s.substr(b, e - b));
}

// A number field: true and *v set for a number (NaN for "nan"/"NaN"), true and *v = NaN for an
// empty field, false for anything else.
inline bool ParseNumber(std::string_view field, double* v) {
  const std::string t = Trim(field);
  if (t.empty()) {
    *v = std::nan("");
    return true;
  }
  const char* b = t.data();
  const char* e = t.data() + t.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, *v);
  return r.ec == std::errc() && r.ptr == e;
}

// Frame numbers and counts of the header and rows: whole numbers that fit an int64 with room to
// spare (from 0 to 2^52), so that converting and counting them cannot overflow.
inline bool FrameNumber(double v) {
  return v >= 0 && v <= 4503599627370496.0 && v == std::floor(v);
}

// Shortest text that reads back as exactly the same double.
inline void AppendNumber(std::string* out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  out->append(buf, r.ptr);
}

// Millimetres per unit of a text file's unit field; 0 when unknown.
inline double MillimetresPer(std::string_view unit) {
  std::string u;
  for (char c : Trim(unit)) u += static_cast<char>(c >= 'A' && c <= 'Z' ? c - 'A' + 'a' : c);
  if (u == "mm") return 1;
  if (u == "cm") return 10;
  if (u == "m") return 1000;
  return 0;
}

}  // namespace yubi::tab_text
