#include "io/files.hpp"

#include <cerrno>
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

void CheckRegularFile(const fs::path& path, const std::string& where, const std::string& field) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);   // follows symlinks
  if (st.type() == fs::file_type::not_found) throw InputError(path.string(), where, field, "file does not exist");
  if (ec) {
    if (ec.value() == ELOOP) throw InputError(path.string(), where, field, "symbolic link loop");
    throw InputError(path.string(), where, field, "cannot read file status: " + ec.message());
  }
  if (fs::is_directory(st)) throw InputError(path.string(), where, field, "is a directory, not a file");
  if (!fs::is_regular_file(st))
    throw InputError(path.string(), where, field, "is not a regular file (a FIFO, socket or device is refused: it may never end)");
}

std::string OutputKind(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_regular_file(dir / kOutputMarker, ec)) return "";
  std::ifstream in(dir / kOutputMarker);
  std::string tool, kind;
  in >> tool >> kind;
  return tool == "lidvel" ? kind : "";
}

namespace {

// Absolute, `..` and symlinks resolved as far as the path exists: "X/sub/.." must mean X.
fs::path Resolved(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p), ec);
  if (ec) r = fs::absolute(p).lexically_normal();
  while (!r.empty() && r.filename().empty() && r != r.root_path()) r = r.parent_path();   // drop a trailing '/'
  return r;
}

// Whether `inner` is `outer` or lies below it (both Resolved()).
bool Within(const fs::path& inner, const fs::path& outer) {
  auto i = inner.begin();
  for (auto o = outer.begin(); o != outer.end(); ++o, ++i)
    if (i == inner.end() || *i != *o) return false;
  return true;
}

}  // namespace

StagedDirectory::StagedDirectory(fs::path target, bool overwrite, std::string kind, const std::vector<fs::path>& inputs)
    : kind_(std::move(kind)) {
  if (target.empty()) throw InputError("", "", "output", "no output directory given");
  const std::string given = target.string();
  target_ = Resolved(target);
  if (target_ == target_.root_path() || target_.filename().empty())
    throw InputError(given, "", "output", "refusing to write over the filesystem root");
  for (const fs::path& in : inputs) {
    if (in.empty()) continue;
    if (Within(Resolved(in), target_))
      throw InputError(given, "", "output", "is or contains the input " + in.string() + ": refusing to replace an input");
  }
  std::error_code ec;
  if (Within(Resolved(fs::current_path(ec)), target_))
    throw InputError(given, "", "output", "is or contains the current directory: refusing to replace it");
  const fs::file_status st = fs::symlink_status(target_, ec);
  if (fs::exists(st)) {
    const bool empty_dir = fs::is_directory(st) && fs::is_empty(target_, ec);
    if (!empty_dir) {
      if (!overwrite) throw InputError(given, "", "output", "already exists and is not empty (use --overwrite)");
      const std::string found = fs::is_directory(st) ? OutputKind(target_) : "";
      if (found.empty())
        throw InputError(given, "", "output",
                         std::string("exists and is not a lidvel output (no ") + kOutputMarker +
                             " marker): --overwrite replaces only a previous lidvel output; remove it yourself or choose another directory");
      if (found != kind_)
        throw InputError(given, "", "output", "is a lidvel " + found + " output, not a " + kind_ + " output: refusing to replace it");
    }
  }
  const fs::path parent = target_.parent_path();
  fs::create_directories(parent, ec);
  if (ec) throw InputError(parent.string(), "", "output", "cannot create directory: " + ec.message());
  staging_ = parent / (target_.filename().string() + ".partial");
  // A staging directory left by a killed run is ours to remove; anything else by that name is not.
  if (fs::exists(fs::symlink_status(staging_, ec))) {
    if (!fs::is_directory(fs::symlink_status(staging_, ec)) || OutputKind(staging_).empty())
      throw InputError(staging_.string(), "", "output", "exists and is not a lidvel staging directory: remove it yourself");
    fs::remove_all(staging_, ec);
  }
  fs::create_directories(staging_, ec);
  if (ec || ::access(staging_.c_str(), W_OK) != 0)
    throw InputError(staging_.string(), "", "output", "cannot create a writable directory: " +
                                                         (ec ? ec.message() : std::string("permission denied")));
  std::ofstream marker(staging_ / kOutputMarker);
  marker << "lidvel " << kind_ << "\n";
  if (!marker) throw InputError((staging_ / kOutputMarker).string(), "", "output", "cannot write the output marker");
}

StagedDirectory::~StagedDirectory() {
  if (!committed_) {
    std::error_code ec;
    fs::remove_all(staging_, ec);
  }
}

void StagedDirectory::Commit() {
  std::error_code ec;
  if (fs::exists(fs::symlink_status(target_, ec))) fs::remove_all(target_, ec);
  fs::rename(staging_, target_, ec);
  if (ec) throw InputError(target_.string(), "", "output", "cannot move the finished output in place: " + ec.message());
  committed_ = true;
}

}  // namespace lidvel::io
