#pragma once
// Errors of bad input name the file, the place in it (line, frame) and the field at fault, so a
// user can find the problem in a long log without a debugger. The core never aborts.
#include <stdexcept>
#include <string>

namespace lidvel {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string where, std::string field, const std::string& what)
      : std::runtime_error(Format(file, where, field, what)),
        file_(std::move(file)), where_(std::move(where)), field_(std::move(field)) {}

  const std::string& file() const { return file_; }
  const std::string& where() const { return where_; }
  const std::string& field() const { return field_; }

 private:
  static std::string Format(const std::string& file, const std::string& where,
                            const std::string& field, const std::string& what) {
    std::string s = file.empty() ? std::string("<input>") : file;
    if (!where.empty()) s += ": " + where;
    if (!field.empty()) s += ": field '" + field + "'";
    return s + ": " + what;
  }
  std::string file_, where_, field_;
};

// A query outside the data a component holds (a pose before the first INS sample, ...).
class RangeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace lidvel
