#include "capwatch/core/io/files.hpp"

#include "capwatch/core/error.hpp"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace capwatch {

namespace fs = std::filesystem;

std::string read_text_file(const std::string& path, const std::string& field) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path, 0, field, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, field, "cannot open file");
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file_atomic(const std::string& path, const std::string& text, const std::string& field) {
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    throw InputError(path, 0, field, std::string("cannot open for writing: ") + std::strerror(errno));
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int write_errno = errno;
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const bool closed = std::fclose(f) == 0;
  if (!written || !flushed || !closed) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, field,
                     std::string("write failed: ") + std::strerror(written ? errno : write_errno));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(path, 0, field, "cannot rename into place: " + ec.message());
  }
}

void ensure_directory(const std::string& path, const std::string& field) {
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) throw InputError(path, 0, field, "cannot create folder: " + ec.message());
}

}  // namespace capwatch
