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

std::string ReadFileBytes(const fs::path& path, int64_t max_bytes, const std::string& what) {
  const std::string name = what.empty() ? path.string() : what + " " + path.string();
  std::error_code ec;
  if (!fs::exists(path, ec)) throw IoError(name + ": no such file");
  if (fs::is_directory(path, ec)) throw IoError(name + ": is a folder, expected a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(name + ": cannot open for reading");
  std::error_code size_ec;
  const uintmax_t size = fs::is_regular_file(path, size_ec) ? fs::file_size(path, size_ec) : 0;
  if (!size_ec && size > static_cast<uintmax_t>(max_bytes)) {
    throw IoError(name + ": " + std::to_string(size) + " bytes, more than the " + std::to_string(max_bytes) +
                  " this reader accepts (corrupt, or not the file meant?)");
  }
  // Read in chunks whatever the size says (files of /proc report 0), still bounded.
  std::string bytes;
  if (!size_ec && size > 0) bytes.reserve(static_cast<size_t>(size));
  char chunk[65536];
  while (in.read(chunk, sizeof chunk) || in.gcount() > 0) {
    bytes.append(chunk, static_cast<size_t>(in.gcount()));
    if (static_cast<int64_t>(bytes.size()) > max_bytes) {
      throw IoError(name + ": more than the " + std::to_string(max_bytes) + " bytes this reader accepts");
    }
  }
  if (in.bad()) throw IoError(name + ": read error");
  return bytes;
}

std::string ReadTextFile(const fs::path& path) {
  return ReadFileBytes(path, kMaxTextFileBytes, "");
}

}  // namespace rgbdhand
