#pragma once
// Writes that never leave half a file behind: write to a temporary name beside the target, then
// rename (atomic on POSIX within one filesystem).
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

// A directory written under DIR.partial and renamed to DIR on Commit(); destroyed uncommitted
// (an error, an interrupt), it removes the partial directory.
class StagedDirectory {
 public:
  StagedDirectory(fs::path target, bool overwrite);
  ~StagedDirectory();
  StagedDirectory(const StagedDirectory&) = delete;
  StagedDirectory& operator=(const StagedDirectory&) = delete;
  const fs::path& staging() const { return staging_; }
  const fs::path& target() const { return target_; }
  void Commit();

 private:
  fs::path target_, staging_;
  bool overwrite_ = false, committed_ = false;
};

}  // namespace lidvel::io
