#pragma once
// Writes that never leave half a file behind: write to a temporary name beside the target, then
// rename (atomic on POSIX within one filesystem). Output directories that never replace what
// lidvel did not write.
#include <filesystem>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

namespace lidvel::io {

namespace fs = std::filesystem;

// The whole file as bytes; InputError naming `field` and the path when it is missing or unreadable.
std::vector<unsigned char> ReadBinaryFile(const fs::path& path, const std::string& field);

void WriteTextAtomic(const fs::path& path, const std::string& text);
// `write` fills a file at the temporary path given to it.
void WriteFileAtomic(const fs::path& path, const std::function<void(const fs::path& tmp)>& write);

// InputError (naming `path`, `where`, `field`) unless `path` is a regular file or a link to one:
// a directory, a FIFO (whose open blocks until a writer comes), a device, a symlink loop or a
// missing file is refused before anything opens it.
void CheckRegularFile(const fs::path& path, const std::string& where, const std::string& field);

// The file lidvel writes into every output directory it creates, holding the output's kind
// ("dataset", "run", "suite", "demo", "bench"); --overwrite replaces only a directory holding
// this marker with the same kind.
inline constexpr const char* kOutputMarker = ".lidvel-output";
// The kind recorded in DIR's marker, empty when DIR holds none.
std::string OutputKind(const fs::path& dir);

// A directory written under DIR.partial and renamed to DIR on Commit(); destroyed uncommitted
// (an error, an interrupt), it removes the partial directory. It refuses, before writing
// anything: a target that is, or contains, one of `inputs` or the current directory; an existing
// non-empty target without `overwrite`; and with `overwrite`, a target that is not a previous
// lidvel output of the same `kind` (no marker, or another kind's).
class StagedDirectory {
 public:
  StagedDirectory(fs::path target, bool overwrite, std::string kind, const std::vector<fs::path>& inputs = {});
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;
  const fs::path& staging() const { return staging_; }
  const fs::path& target() const { return target_; }
  void Commit();

 private:
  fs::path target_, staging_;
  std::string kind_;
  bool committed_ = false;
};

}  // namespace lidvel::io
