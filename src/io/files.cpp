#include "io/files.hpp"

#include <fstream>
#include <iterator>
#include <unistd.h>

#include "common/error.hpp"

namespace lidvel::io {

static fs::path TempName(const fs::path& path) {
  return path.parent_path() / (path.filename().string() + ".tmp" + std::to_string(::getpid()));
}

std::vector<unsigned char> ReadBinaryFile(const fs::path& path, const std::string& field) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path.string(), "", field, "not a readable file");
  std::ifstream in(path, std::ios::binary);
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) throw InputError(path.string(), "", field, "read failed");
  return bytes;
}

void WriteFileAtomic(const fs::path& path, const std::function<void(const fs::path&)>& write) {
  const fs::path tmp = TempName(path);
  try {
    write(tmp);
    fs::rename(tmp, path);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
}

void WriteTextAtomic(const fs::path& path, const std::string& text) {
  WriteFileAtomic(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    if (!out) throw InputError(path.string(), "", "", "cannot open for writing");
    out << text;
    out.close();
    if (!out) throw InputError(path.string(), "", "", "write failed (disk full?)");
  });
}

StagedDirectory::StagedDirectory(fs::path target, bool overwrite)
    : target_(std::move(target)), overwrite_(overwrite) {
  if (target_.empty()) throw InputError("", "", "output", "no output directory given");
  if (fs::exists(target_) && !overwrite_ && !(fs::is_directory(target_) && fs::is_empty(target_)))
    throw InputError(target_.string(), "", "output", "already exists and is not empty (use --overwrite)");
  const fs::path parent = fs::absolute(target_).parent_path();
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) throw InputError(parent.string(), "", "output", "cannot create directory: " + ec.message());
  staging_ = parent / (target_.filename().string() + ".partial");
  fs::remove_all(staging_, ec);
  fs::create_directories(staging_, ec);
  if (ec || ::access(staging_.c_str(), W_OK) != 0)
    throw InputError(staging_.string(), "", "output", "cannot create a writable directory: " +
                                                         (ec ? ec.message() : std::string("permission denied")));
}

StagedDirectory::~StagedDirectory() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void StagedDirectory::Commit() {
  std::error_code ec;
  if (fs::exists(target_)) fs::remove_all(target_, ec);
  fs::rename(staging_, target_, ec);
  if (ec) throw InputError(target_.string(), "", "output", "cannot move the finished output in place: " + ec.message());
  committed_ = true;
}

}  // namespace lidvel::io
