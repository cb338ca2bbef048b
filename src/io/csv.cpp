#include "io/csv.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/error.hpp"
#include "io/files.hpp"

namespace lidvel::io {

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::stringstream ss(line);
  while (std::getline(ss, cell, ',')) {
    while (!cell.empty() && (cell.back() == '\r' || cell.back() == ' ')) cell.pop_back();
    size_t b = 0;
    while (b < cell.size() && cell[b] == ' ') ++b;
    out.push_back(cell.substr(b));
  }
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

CsvReader::CsvReader(const std::string& path, const std::vector<std::string>& required) : path_(path) {
  CheckRegularFile(path, "", "");
  std::ifstream in(path);
  if (!in) throw InputError(path, "", "", "cannot open file");
  std::string l;
  while (std::getline(in, l)) lines_.push_back(l);
  if (lines_.empty()) throw InputError(path, "line 1", "", "empty file, expected a header row");
  header_ = SplitCsvLine(lines_[0]);
  cursor_ = 1;
  for (const std::string& c : required) {
    bool found = false;
    for (const std::string& h : header_) found |= (h == c);
    if (!found) throw InputError(path, "line 1", c, "missing column in the header");
  }
}

bool CsvReader::Next() {
  while (cursor_ < lines_.size()) {
    const std::string& l = lines_[cursor_++];
    line_no_ = static_cast<int>(cursor_);
    if (l.find_first_not_of(" \r\t") == std::string::npos) continue;
    row_ = SplitCsvLine(l);
    if (row_.size() != header_.size())
      throw InputError(path_, Where(), "", "row has " + std::to_string(row_.size()) + " cells, header has " +
                                               std::to_string(header_.size()));
    return true;
  }
  return false;
}

size_t CsvReader::Index(const std::string& column) const {
  for (size_t i = 0; i < header_.size(); ++i)
    if (header_[i] == column) return i;
  throw InputError(path_, "line 1", column, "missing column");
}

const std::string& CsvReader::Text(const std::string& column) const { return row_[Index(column)]; }

bool CsvReader::Has(const std::string& column) const {
  for (const std::string& h : header_)
    if (h == column) return true;
  return false;
}

double CsvReader::Number(const std::string& column) const {
  const std::string& s = Text(column);
  try {
    size_t used = 0;
    const double v = std::stod(s, &used);
    if (used != s.size() || !std::isfinite(v)) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw InputError(path_, Where(), column, "'" + s + "' is not a finite number");
  }
}

long CsvReader::Integer(const std::string& column) const {
  const std::string& s = Text(column);
  try {
    size_t used = 0;
    const long v = std::stol(s, &used);
    if (used != s.size()) throw std::invalid_argument(s);
    return v;
  } catch (const std::exception&) {
    throw InputError(path_, Where(), column, "'" + s + "' is not an integer");
  }
}

}  // namespace lidvel::io
