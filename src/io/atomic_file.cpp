#include <atomic>
#include <fstream>
#include <sstream>
#include <system_error>

#include <unistd.h>

#include "rgbdhand/error.h"
#include "rgbdhand/image_io.h"

namespace rgbdhand {

namespace fs = std::filesystem;

AtomicFile::AtomicFile(fs::path path) : path_(std::move(path)) {
  static std::atomic<int> counter{0};
  const fs::path parent = path_.has_parent_path() ? path_.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(parent, ec)) {
    throw IoError("cannot write " + path_.string() + ": folder " + parent.string() + " does not exist");
  }
  if (fs::is_directory(path_, ec)) {
    throw IoError("cannot write " + path_.string() + ": it is a folder");
  }
  // Same folder (so rename is atomic), same extension (so format-by-extension writers still work).
  tmp_ = parent / ("." + path_.stem().string() + ".partial-" + std::to_string(::getpid()) + "-" +
                   std::to_string(counter++) + path_.extension().string());
}

AtomicFile::~AtomicFile() {
  if (committed_) return;
  std::error_code ignored;
  fs::remove(tmp_, ignored);
}

void AtomicFile::Commit() {
  std::error_code ec;
  fs::rename(tmp_, path_, ec);
  if (ec) throw IoError("cannot write " + path_.string() + ": " + ec.message());
  committed_ = true;
}

void WriteFileAtomically(const fs::path& path, const std::function<void(const fs::path& tmp)>& writer) {
  AtomicFile file(path);
  writer(file.tmp());  // on an exception the destructor removes the temporary file
  file.Commit();
}

std::string ReadTextFile(const fs::path& path) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(path.string() + ": no such file");
  if (fs::is_directory(path, ec)) throw IoError(path.string() + ": is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open for reading");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw IoError(path.string() + ": read error");
  return s.str();
}

}  // namespace rgbdhand
