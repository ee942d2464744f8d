#pragma once

#include <fstream>
#include <string>
#include <vector>

#include "util/error.h"

namespace yubi {

// Reads a CSV file with a header line, row by row, keeping line numbers for error messages.
// Fields are plain (no quoting): yubi's CSV files never put commas inside a field.
class CsvReader {
 public:
  // Opens `path` and checks that its header starts with `required_columns` in that order.
  CsvReader(const std::string& path, const std::vector<std::string>& required_columns);

  // Reads the next row into fields; false at end of file. Blank lines are skipped. A last line
  // without its line end (its writer was killed mid-line) is not a row: cut_line() says so.
  bool Next(std::vector<std::string>* fields);
  // The line number of a last line without its line end, once Next has reached it; 0 if none.
  int cut_line() const { return cut_line_; }
  const std::vector<std::string>& header() const { return header_; }
  int line() const { return line_; }
  const std::string& path() const { return path_; }
  // Index of a column by name, or -1.
  int Column(const std::string& name) const;

  [[noreturn]] void Fail(const std::string& problem) const;
  double ToDouble(const std::string& field, const char* column) const;
  int64_t ToInt(const std::string& field, const char* column) const;

 private:
  std::string path_;
  std::ifstream in_;
  std::vector<std::string> header_;
  int line_ = 0;
  int cut_line_ = 0;
};

std::vector<std::string> SplitCsvLine(const std::string& line);

}  // namespace yubi
