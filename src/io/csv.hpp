#pragma once
// A strict reader for the project's CSV files: the header must name the expected columns, every
// row must have them all, every number must parse; errors name the file, line and column.
#include <string>
#include <vector>

namespace lidvel::io {

class CsvReader {
 public:
  CsvReader(const std::string& path, const std::vector<std::string>& required_columns);

  bool Next();                                    // advances to the next non-empty row
  double Number(const std::string& column) const; // finite double, or InputError
  long Integer(const std::string& column) const;
  const std::string& Text(const std::string& column) const;
  bool Has(const std::string& column) const;      // an optional column is in the header
  int line() const { return line_no_; }
  const std::string& path() const { return path_; }
  std::string Where() const { return "line " + std::to_string(line_no_); }

 private:
  size_t Index(const std::string& column) const;
  std::string path_;
  std::vector<std::string> header_;
  std::vector<std::string> row_;
  std::vector<std::string> lines_;
  size_t cursor_ = 0;
  int line_no_ = 1;
};

std::vector<std::string> SplitCsvLine(const std::string& line);

}  // namespace lidvel::io
