#include "util/csv.h"

#include <cmath>

namespace yubi {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == ',') {
      out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur.push_back(c);
    }
  }
  out.push_back(cur);
  return out;
}

CsvReader::CsvReader(const std::string& path, const std::vector<std::string>& required)
    : path_(path), in_(path) {
  if (!in_) throw InputError(path + ": cannot be read");
  std::string line;
  if (!std::getline(in_, line)) throw InputError(path + ": empty file, expected a header line");
  line_ = 1;
  header_ = SplitCsvLine(line);
  for (size_t i = 0; i < required.size(); ++i) {
    if (i >= header_.size() || header_[i] != required[i]) {
      std::string want;
      for (const auto& r : required) want += (want.empty() ? "" : ",") + r;
      Fail("header must start with '" + want + "'");
    }
  }
}

bool CsvReader::Next(std::vector<std::string>* fields) {
  std::string line;
  while (std::getline(in_, line)) {
    ++line_;
    if (line.empty() || line == "\r") continue;
    // Every writer ends its lines: a last line without its newline was cut short (the writer was
    // killed mid-line) and is not data.
    if (in_.eof()) {
      cut_line_ = line_;
      return false;
    }
    *fields = SplitCsvLine(line);
    if (fields->size() < header_.size())
      Fail("expected " + std::to_string(header_.size()) + " fields, got " +
           std::to_string(fields->size()));
    return true;
  }
  return false;
}

int CsvReader::Column(const std::string& name) const {
  for (size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == name) return static_cast<int>(i);
  return -1;
}

void CsvReader::Fail(const std::string& problem) const {
  throw InputError(path_ + ":" + std::to_string(line_) + ": " + problem);
}

double CsvReader::ToDouble(const std::string& field, const char* column) const {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(field, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != field.size() || !std::isfinite(v))
    Fail(std::string(column) + ": expected a number, got '" + field + "'");
  return v;
}

int64_t CsvReader::ToInt(const std::string& field, const char* column) const {
  size_t used = 0;
  int64_t v = 0;
  try {
    v = std::stoll(field, &used);
  } catch (...) {
    used = 0;
  }
  if (used == 0 || used != field.size())
    Fail(std::string(column) + ": expected a whole number, got '" + field + "'");
  return v;
}

}  // namespace yubi
