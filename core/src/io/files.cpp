#include "capwatch/core/io/files.hpp"

#include "capwatch/core/limits.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/csv.hpp"
#include "capwatch/core/parse.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <optional>
#include <ostream>
#include <sstream>

namespace capwatch {

namespace fs = std::filesystem;

namespace {

std::string reason(int err) { return std::strerror(err); }

// The rest of `in`, refused beyond limits::input_bytes: a device that never ends (/dev/zero) or a
// file too large for memory is an error naming the limit, not a hang or bad_alloc.
std::string read_rest(std::istream& in, const std::string& path, const std::string& field) {
  std::string out;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    out.append(buf, static_cast<std::size_t>(in.gcount()));
    if (static_cast<double>(out.size()) > limits::input_bytes.max) {
      throw InputError(path, 0, field,
                       "more than " + limit_number_text(limits::input_bytes.max) +
                           " bytes (the limit input_bytes)");
    }
  }
  if (in.bad()) throw InputError(path, 0, field, "read error");
  return out;
}

// The bytes of a file as they are on disk (no BOM handling): what the manifest checksums.
std::string read_raw(const std::string& path, const std::string& field) {
  std::ifstream in = open_input_file(path, field);
  return read_rest(in, path, field);
}

std::uint64_t count_lines(std::string_view bytes) {
  return static_cast<std::uint64_t>(std::count(bytes.begin(), bytes.end(), '\n'));
}

std::string hex64(std::uint64_t v) {
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(v));
  return buf;
}

// fsync of a folder, so that the renames inside it survive a crash.
void sync_directory(const std::string& dir) {
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw OutputError(dir + ": cannot open folder to sync: " + reason(errno));
  const bool ok = ::fsync(fd) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok && err != EINVAL) throw OutputError(dir + ": sync failed: " + reason(err));
}

// The operating system reads a path up to its first NUL: refuse one rather than use a shorter path.
void check_path(const std::string& path, const std::string& field) {
  if (path.empty()) throw InputError(field.empty() ? "file name" : field, "empty file name");
  if (path.find('\0') != std::string::npos) {
    throw InputError(path, 0, field, "the path contains a NUL byte");
  }
}

}  // namespace

bool path_within(const fs::path& inner, const fs::path& outer) {
  auto o = outer.begin();
  for (auto i = inner.begin(); o != outer.end(); ++i, ++o) {
    if (i == inner.end() || *i != *o) return false;
  }
  return true;
}

namespace {

// The inputs of the command running on this thread (InputRecord).
struct RecordedInput {
  dev_t device = 0;
  ino_t inode = 0;
  std::string path;       // as the command named it, for messages
  std::string canonical;  // for the folder test
};
// An output path the command has claimed (check_not_an_input, OutputFolder): no other output of
// the same command may be it, lie in it (a folder) or hold it.
struct ClaimedOutput {
  fs::path path;  // absolute, normalised, symbolic links resolved where they exist
  std::string field;
  bool folder = false;
};
struct InputRecords {
  int depth = 0;         // live InputRecord objects
  int unrecorded = 0;    // live Unrecorded scopes: an OutputFolder reading its own manifest
  std::vector<RecordedInput> inputs;
  std::vector<std::pair<dev_t, ino_t>> written;  // files this command wrote: never its inputs
  std::vector<ClaimedOutput> outputs;
};
thread_local InputRecords t_inputs;

struct Unrecorded {
  Unrecorded() { ++t_inputs.unrecorded; }
  ~Unrecorded() { --t_inputs.unrecorded; }
  Unrecorded(const Unrecorded&) = delete;
  Unrecorded& operator=(const Unrecorded&) = delete;
};

// The file's device and inode, or false when it cannot be stat'ed.
bool file_id(const std::string& path, struct stat& st) { return ::stat(path.c_str(), &st) == 0; }
bool is_file(const struct stat& st, dev_t device, ino_t inode) {
  return st.st_dev == device && st.st_ino == inode;
}

// The recorded input that the file `st` is, or none.
const RecordedInput* recorded_input(const struct stat& st) {
  for (const RecordedInput& r : t_inputs.inputs) {
    if (is_file(st, r.device, r.inode)) return &r;
  }
  return nullptr;
}

void record_input(const std::string& path) {
  if (t_inputs.depth == 0 || t_inputs.unrecorded > 0) return;
  struct stat st {};
  if (!file_id(path, st) || !S_ISREG(st.st_mode)) return;  // a device or FIFO
  if (recorded_input(st) != nullptr) return;
  for (const auto& [device, inode] : t_inputs.written) {
    if (is_file(st, device, inode)) return;  // read back what it wrote
  }
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(path, ec);
  t_inputs.inputs.push_back({st.st_dev, st.st_ino, path, ec ? std::string() : canonical.string()});
}

// Claims `path` as an output of the running command under `field` (a folder, or a file): an
// InputError when another of its outputs is the same path, lies in this folder or holds this path.
// The same field may claim its path again (a file checked before the work and again when written).
void claim_output(const std::string& path, const std::string& field, bool folder) {
  if (t_inputs.depth == 0) return;
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path, ec), ec).lexically_normal();
  if (ec) return;
  if (!p.has_filename()) p = p.parent_path();
  for (const ClaimedOutput& c : t_inputs.outputs) {
    if (c.field == field) continue;
    if (c.path == p) {
      throw InputError(path, 0, field, "is also the output of " + c.field + "; choose another path");
    }
    if (c.folder && path_within(p, c.path)) {
      throw InputError(path, 0, field,
                       "lies in " + c.path.string() + ", the folder " + c.field +
                           " writes whole: choose a path outside it");
    }
    if (folder && path_within(c.path, p)) {
      throw InputError(path, 0, field,
                       "holds " + c.path.string() + ", the output of " + c.field +
                           ": choose a folder that does not");
    }
  }
  t_inputs.outputs.push_back({p, field, folder});
}

void record_output(const std::string& path) {
  struct stat st {};
  if (t_inputs.depth > 0 && file_id(path, st)) t_inputs.written.emplace_back(st.st_dev, st.st_ino);
}

}  // namespace

InputRecord::InputRecord() { ++t_inputs.depth; }

InputRecord::~InputRecord() {
  if (--t_inputs.depth == 0) {
    t_inputs.inputs.clear();
    t_inputs.written.clear();
    t_inputs.outputs.clear();
  }
}

namespace {
/// The length of the well-formed UTF-8 character (RFC 3629: no overlong forms, no surrogates, at
/// most U+10FFFF) that starts at `at`, or 0 when the bytes there are not one.
std::size_t utf8_length_at(std::string_view s, std::size_t at) {
  const auto byte = [&](std::size_t k) {
    return at + k < s.size() ? static_cast<unsigned char>(s[at + k]) : 0u;
  };
  const unsigned b0 = byte(0);
  if (b0 < 0x80) return 1;
  const auto cont = [](unsigned b, unsigned lo = 0x80, unsigned hi = 0xBF) {
    return b >= lo && b <= hi;
  };
  if (b0 >= 0xC2 && b0 <= 0xDF) return cont(byte(1)) ? 2 : 0;
  if (b0 >= 0xE0 && b0 <= 0xEF) {
    const unsigned lo = b0 == 0xE0 ? 0xA0 : 0x80, hi = b0 == 0xED ? 0x9F : 0xBF;
    return cont(byte(1), lo, hi) && cont(byte(2)) ? 3 : 0;
  }
  if (b0 >= 0xF0 && b0 <= 0xF4) {
    const unsigned lo = b0 == 0xF0 ? 0x90 : 0x80, hi = b0 == 0xF4 ? 0x8F : 0xBF;
    return cont(byte(1), lo, hi) && cont(byte(2)) && cont(byte(3)) ? 4 : 0;
  }
  return 0;
}

}  // namespace

void check_utf8(std::string_view text, const std::string& path, const std::string& field,
                long first_line) {
  long line = first_line;
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8_length_at(text, i);
    if (n == 0 || text[i] == '\0') {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02X", static_cast<unsigned char>(text[i]));
      throw InputError(path, line, field,
                       std::string("byte ") + hex +
                           (text[i] == '\0' ? " (NUL) in the text"
                                             : " is not part of a valid UTF-8 character") +
                           " (the file is read as UTF-8)");
    }
    if (text[i] == '\n') ++line;
    i += n;
  }
}

std::ifstream open_input_file(const std::string& path, const std::string& field) {
  check_path(path, field);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_directory(st)) throw InputError(path, 0, field, "is a directory, not a file");
  // A FIFO without a writer would block the open for ever, a device never end: inputs are files.
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    throw InputError(path, 0, field, not_a_regular_file(st) + "; read a file");
  }
  errno = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw InputError(path, 0, field,
                     "cannot open file" + (err != 0 ? ": " + reason(err) : std::string()));
  }
  record_input(path);
  return in;
}

void skip_utf8_bom(std::istream& in) {
  if (in.peek() != 0xEF) return;
  const auto start = in.tellg();
  char b[3] = {};
  in.read(b, 3);
  if (in.gcount() == 3 && b[1] == '\xBB' && b[2] == '\xBF') return;
  in.clear();
  if (start != std::istream::pos_type(-1)) in.seekg(start);
}

bool read_line(std::istream& in, std::string& line, const std::string& source, long line_no) {
  line.clear();
  std::streambuf* buf = in.rdbuf();
  if (buf == nullptr || !in.good()) {
    in.setstate(std::ios::failbit);
    return false;
  }
  for (;;) {
    const int c = buf->sbumpc();
    if (c == std::char_traits<char>::eof()) {
      in.setstate(line.empty() ? std::ios::eofbit | std::ios::failbit : std::ios::eofbit);
      return !line.empty();
    }
    if (c == '\n') return true;
    line.push_back(static_cast<char>(c));
    if (static_cast<double>(line.size()) > limits::line_bytes.max) {
      throw InputError(source, line_no, "",
                       "line longer than " + limit_number_text(limits::line_bytes.max) +
                           " bytes (the limit line_bytes)");
    }
  }
}

std::string read_text_file(const std::string& path, const std::string& field) {
  std::ifstream in = open_input_file(path, field);
  skip_utf8_bom(in);
  return read_rest(in, path, field);
}

namespace {
std::vector<ManifestEntry> read_manifest(const std::string& dir);  // below, with the manifest

// The files a results folder's manifest lists (read as none of the command's inputs), or nullopt
// when the manifest does not read. The caller has seen that `dir` holds one.
std::optional<std::vector<std::string>> manifest_files(const std::string& dir) {
  try {
    const Unrecorded own;
    std::vector<std::string> files;
    for (const ManifestEntry& e : read_manifest(dir)) files.push_back(e.file);
    return files;
  } catch (const InputError&) {
    return std::nullopt;
  }
}
}  // namespace

std::string not_a_regular_file(const fs::file_status& st) {
  return fs::is_directory(st) ? "is a directory, not a file"
                              : "is not a regular file (a device, FIFO or socket)";
}

std::optional<InputFileProblem> input_file_problem(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) return InputFileProblem{true, "no such file"};
  if (ec || fs::is_regular_file(st)) return std::nullopt;
  return InputFileProblem{false, not_a_regular_file(st)};
}

namespace {
// check_output_path and check_stream_output_path after the kind of entry: the folder the name
// goes into (when `need_folder`: a name that does not exist yet, or one the atomic write's rename
// replaces), the inputs of the command, and the results folders' manifests.
void check_output_rest(const std::string& path, const std::string& field, bool need_folder);
}  // namespace

void check_output_path(const std::string& path, const std::string& field) {
  check_path(path, field);  // an empty name included
  // The atomic write's rename replaces whatever the name holds: a folder fails late, and a device,
  // FIFO or socket (/dev/null, /dev/full, /dev/stdout) would be replaced by a regular file. Only a
  // missing name or a regular file (through symbolic links) is written.
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::exists(st) && !fs::is_regular_file(st)) {
    throw InputError(path, 0, field, not_a_regular_file(st) + "; write to a file");
  }
  check_output_rest(path, field, /*need_folder=*/true);
}

void check_stream_output_path(const std::string& path, const std::string& field) {
  check_path(path, field);
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (fs::is_fifo(st)) {
    // Without a reader, a non-blocking open fails with ENXIO where a blocking one would wait.
    const int fd = ::open(path.c_str(), O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      throw InputError(path, 0, field,
                       errno == ENXIO ? "is a FIFO that no process reads: opening it would block "
                                        "until one does"
                                      : "cannot open for writing: " + reason(errno));
    }
    ::close(fd);
  } else if (fs::exists(st) && !fs::is_regular_file(st) && !fs::is_character_file(st)) {
    throw InputError(path, 0, field,
                     not_a_regular_file(st) + "; write to a file, a terminal or a FIFO with a reader");
  }
  check_output_rest(path, field, /*need_folder=*/!fs::exists(st));
}

namespace {
void check_output_rest(const std::string& path, const std::string& field, bool need_folder) {
  std::error_code ec;
  fs::path parent = fs::path(path).parent_path();
  if (parent.empty()) parent = ".";
  const fs::file_status parent_st = fs::status(parent, ec);
  if (need_folder && !fs::exists(parent_st)) {
    throw InputError(path, 0, field, "the folder " + parent.string() + " does not exist");
  }
  if (need_folder && !fs::is_directory(parent_st)) {
    throw InputError(path, 0, field, parent.string() + " is not a folder");
  }
  if (need_folder && ::access(parent.c_str(), W_OK | X_OK) != 0) {
    throw InputError(path, 0, field,
                     "cannot write in the folder " + parent.string() + ": " + reason(errno));
  }
  check_not_an_input(path, field);
  // A file that a results folder's manifest lists is part of that folder: replaced alone by a
  // command, it would leave the folder at odds with its manifest (the next reader refuses it). A
  // manifest that does not read is no results folder of ours.
  if (t_inputs.depth > 0 && fs::exists(parent / kManifestName, ec)) {
    const std::optional<std::vector<std::string>> listed = manifest_files(parent.string());
    if (listed && std::find(listed->begin(), listed->end(), fs::path(path).filename().string()) !=
                      listed->end()) {
      throw InputError(path, 0, field,
                       "is listed in " + (parent / kManifestName).string() +
                           ": replacing it would leave that results folder inconsistent; write "
                           "elsewhere");
    }
  }
}
}  // namespace

void check_not_an_input(const std::string& path, const std::string& field) {
  claim_output(path, field, /*folder=*/false);
  struct stat st {};
  if (t_inputs.inputs.empty() || !file_id(path, st)) return;
  if (const RecordedInput* input = recorded_input(st)) {
    throw InputError(path, 0, field,
                     "is an input of this command (read as " + input->path +
                         "): writing it would replace the input; choose another path");
  }
}

void write_file_atomic(const std::string& path, const std::string& text, const std::string& field) {
  check_output_path(path, field);
  const std::string tmp = path + ".tmp." + std::to_string(::getpid());
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (f == nullptr) {
    throw InputError(path, 0, field, "cannot open for writing: " + reason(errno));
  }
  const bool written = std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int write_errno = errno;
  const bool flushed = std::fflush(f) == 0 && ::fsync(::fileno(f)) == 0;
  const int flush_errno = errno;
  const bool closed = std::fclose(f) == 0;
  if (!written || !flushed || !closed) {
    const int err = !written ? write_errno : !flushed ? flush_errno : errno;
    std::remove(tmp.c_str());
    throw OutputError(path + ": write failed: " + reason(err));
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw OutputError(path + ": cannot rename into place: " + ec.message());
  }
  record_output(path);
}

void ensure_directory(const std::string& path, const std::string& field) {
  check_path(path, field);
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) throw InputError(path, 0, field, "cannot create folder: " + ec.message());
}

void check_stream(std::ostream& out, const std::string& what) {
  errno = 0;
  out.flush();
  if (!out) {
    const int err = errno;
    throw OutputError(what + ": write failed" + (err != 0 ? ": " + reason(err) : std::string()));
  }
}

std::uint64_t fnv1a64(std::string_view bytes) {
  std::uint64_t h = 14695981039346656037ULL;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ULL;
  }
  return h;
}

std::string fingerprint(std::string_view bytes) {
  return std::to_string(bytes.size()) + " bytes, FNV-1a " + hex64(fnv1a64(bytes));
}

namespace {

constexpr const char* kManifestHeader = "file,bytes,lines,fnv1a64";

std::uint64_t parse_u64(std::string_view text, int base, const SourceRef& where) {
  const std::string t(text);
  char* end = nullptr;
  errno = 0;
  const unsigned long long v = std::strtoull(t.c_str(), &end, base);
  if (t.empty() || t.front() == '-' || *end != '\0' || errno == ERANGE) {
    throw InputError(where.source, where.line, where.field,
                     quoted_excerpt(t) + " is not a " + (base == 16 ? "hexadecimal " : "") +
                         "non-negative integer");
  }
  return v;
}

// "<name>.tmp-<digits>": the temporary folder of an OutputFolder for <name>, nothing else.
bool is_stale_temporary(const std::string& entry, const std::string& name) {
  const std::string prefix = name + ".tmp-";
  if (entry.size() <= prefix.size() || entry.compare(0, prefix.size(), prefix) != 0) return false;
  return std::all_of(entry.begin() + static_cast<std::ptrdiff_t>(prefix.size()), entry.end(),
                     [](char c) { return c >= '0' && c <= '9'; });
}

std::vector<ManifestEntry> read_manifest(const std::string& dir) {
  const std::string path = (fs::path(dir) / kManifestName).string();
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    throw InputError(path, 0, "",
                     "missing: not a complete capwatch results folder (an interrupted run, or "
                     "written before manifests existed)");
  }
  CsvReader in(path);
  if (!in.next() || in.text() != kManifestHeader) {
    throw InputError(path, 1, "header", "expected '" + std::string(kManifestHeader) + "'");
  }
  std::vector<ManifestEntry> entries;
  while (in.next()) {
    const auto& f = in.fields();
    if (f.size() != 4) {
      throw InputError(path, in.line(), "", "expected 4 columns, got " + std::to_string(f.size()));
    }
    ManifestEntry e;
    e.file = std::string(f[0]);
    if (e.file.empty() || e.file.find('/') != std::string::npos || e.file == "." ||
        e.file == "..") {
      throw InputError(path, in.line(), "file", quoted_excerpt(e.file) + " is not a file name");
    }
    e.bytes = parse_u64(f[1], 10, {path, in.line(), "bytes"});
    e.lines = parse_u64(f[2], 10, {path, in.line(), "lines"});
    e.fnv1a64 = parse_u64(f[3], 16, {path, in.line(), "fnv1a64"});
    entries.push_back(std::move(e));
  }
  return entries;
}

}  // namespace

std::vector<ManifestEntry> verify_manifest(const std::string& dir,
                                           const std::vector<std::string>& required) {
  const std::vector<ManifestEntry> entries = read_manifest(dir);
  const std::string manifest = (fs::path(dir) / kManifestName).string();
  for (const std::string& name : required) {
    const bool listed = std::any_of(entries.begin(), entries.end(),
                                    [&](const ManifestEntry& e) { return e.file == name; });
    if (!listed) throw InputError(manifest, 0, name, "not listed (an incomplete results folder)");
  }
  for (const ManifestEntry& e : entries) {
    const std::string path = (fs::path(dir) / e.file).string();
    const std::string bytes = read_raw(path, "");
    const std::uint64_t lines = count_lines(bytes);
    if (lines != e.lines) {
      throw InputError(path, 0, "",
                       "has " + std::to_string(lines) + " lines, " + kManifestName + " says " +
                           std::to_string(e.lines) + " (rows deleted or added)");
    }
    if (bytes.size() != e.bytes) {
      throw InputError(path, 0, "",
                       "has " + std::to_string(bytes.size()) + " bytes, " + kManifestName +
                           " says " + std::to_string(e.bytes) + " (truncated or altered)");
    }
    if (fnv1a64(bytes) != e.fnv1a64) {
      throw InputError(path, 0, "",
                       std::string("checksum differs from ") + kManifestName + " (altered)");
    }
  }
  return entries;
}

OutputFolder::OutputFolder(const std::string& out, const std::string& field,
                           std::vector<std::string> names)
    : out_(out), field_(field) {
  std::sort(names.begin(), names.end());
  if (out.empty()) throw InputError(field, "empty folder name");
  check_path(out, field);
  claim_output(out, field, /*folder=*/true);
  std::error_code ec;
  fs::path target = fs::absolute(out, ec).lexically_normal();
  if (ec) throw InputError(out, 0, field, "cannot resolve the folder: " + ec.message());
  if (!target.has_filename()) target = target.parent_path();
  const std::string name = target.filename().string();
  if (name.empty() || name == "." || name == "..") {
    throw InputError(out, 0, field, "is not a folder name");
  }
  target_ = target.string();
  const std::string parent = target.parent_path().string();
  ensure_directory(parent, field);

  // The lock: flock on <out>.capwatch-lock (a name of our own: "<out>.lock" could be a user's
  // yarn.lock). A lock file removed by its previous holder between our open and our flock is a
  // different inode than the path names now: then we try again.
  lock_path_ = target_ + ".capwatch-lock";
  for (int attempt = 0; lock_fd_ < 0; ++attempt) {
    const int fd = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      throw InputError(out, 0, field, "cannot create " + lock_path_ + ": " + reason(errno));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd);
      if (err == EWOULDBLOCK) {
        throw InputError(out, 0, field,
                         "another capwatch is writing this folder (" + lock_path_ +
                             " is locked); wait for it to finish or choose another folder");
      }
      throw InputError(out, 0, field, "cannot lock " + lock_path_ + ": " + reason(err));
    }
    struct stat held {}, named {};
    if (::fstat(fd, &held) == 0 && ::stat(lock_path_.c_str(), &named) == 0 &&
        held.st_ino == named.st_ino && held.st_dev == named.st_dev) {
      lock_fd_ = fd;
    } else {
      ::close(fd);
      if (attempt >= 8) {
        throw InputError(out, 0, field, "another capwatch is writing this folder (" + lock_path_ +
                                            " keeps changing)");
      }
    }
  }

  try {
    // Under the lock no other writer is active: leftovers of an interrupted run (exactly
    // "<name>.tmp-<pid>") are stale. A folder moved aside by a failed replace (".tmp-old-<pid>")
    // is the user's old results and is left alone.
    for (const auto& entry : fs::directory_iterator(parent, ec)) {
      if (is_stale_temporary(entry.path().filename().string(), name)) {
        fs::remove_all(entry.path(), ec);
      }
    }
    check_replaceable(names.empty() ? nullptr : &names);
    tmp_ = target_ + ".tmp-" + std::to_string(::getpid());
    if (!fs::create_directory(tmp_, ec) || ec) {
      throw InputError(out, 0, field, "cannot create folder " + tmp_ + ": " + ec.message());
    }
  } catch (...) {
    ::unlink(lock_path_.c_str());
    ::close(lock_fd_);
    throw;
  }
}

bool OutputFolder::check_replaceable(const std::vector<std::string>* written) const {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(target_, ec);
  if (!fs::exists(st)) return false;
  if (fs::is_symlink(st)) {
    // Replacing it would replace the link, not the folder it points to.
    throw InputError(out_, 0, field_, "is a symbolic link: give the folder itself");
  }
  if (!fs::is_directory(st)) throw InputError(out_, 0, field_, "exists and is not a folder");
  // A results folder of ours: a manifest that reads, and nothing in the folder but regular files
  // it lists. Without one (written before manifests existed): regular files only, and at commit
  // only of the names written now, i.e. an earlier run of the same command. Anything else, or a
  // folder that cannot be listed, is refused: replacing it would delete the user's files.
  const fs::path canonical = fs::weakly_canonical(target_, ec);
  if (!ec) {
    for (const RecordedInput& r : t_inputs.inputs) {
      if (!r.canonical.empty() && path_within(fs::path(r.canonical), canonical)) {
        throw InputError(out_, 0, field_,
                         "holds " + r.path + ", an input of this command: replacing the folder "
                         "would delete it; choose another folder");
      }
    }
  }
  std::vector<std::string> listed;
  if (fs::exists(fs::path(target_) / kManifestName, ec)) {
    std::optional<std::vector<std::string>> files = manifest_files(target_);
    if (!files) refuse_foreign(kManifestName);
    listed = std::move(*files);
    listed.push_back(kManifestName);
    std::sort(listed.begin(), listed.end());
  }
  const bool have_manifest = !listed.empty();
  fs::directory_iterator it(target_, ec);
  for (; !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string n = it->path().filename().string();
    std::error_code type_ec;
    const bool regular = fs::is_regular_file(it->symlink_status(type_ec)) && !type_ec;
    const bool known = have_manifest ? std::binary_search(listed.begin(), listed.end(), n)
                                     : written == nullptr ||
                                           std::binary_search(written->begin(), written->end(), n);
    if (!regular || !known) refuse_foreign(n);
  }
  if (ec) throw InputError(out_, 0, field_, "cannot list the folder: " + ec.message());
  return true;
}

void OutputFolder::refuse_foreign(const std::string& entry) const {
  throw InputError(out_, 0, field_,
                   "exists and is not a capwatch results folder (it holds " +
                       quoted_excerpt(entry) + ", which " + kManifestName +
                       " does not list or this command does not write); remove it or choose "
                       "another folder");
}

OutputFolder::~OutputFolder() {
  std::error_code ec;
  if (!committed_ && !tmp_.empty()) fs::remove_all(tmp_, ec);
  // Unlinked while still held: a writer that opened the old file sees a changed inode and retries.
  ::unlink(lock_path_.c_str());
  ::close(lock_fd_);
}

void OutputFolder::commit() {
  if (committed_) return;
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(tmp_, ec)) {
    if (entry.is_regular_file() && entry.path().filename() != kManifestName) {
      names.push_back(entry.path().filename().string());
    }
  }
  if (ec) throw OutputError(tmp_ + ": cannot list folder: " + ec.message());
  std::sort(names.begin(), names.end());
  std::string manifest = std::string(kManifestHeader) + "\n";
  const Unrecorded own;  // the files of this run's folder are outputs, not inputs
  for (const std::string& n : names) {
    const std::string bytes = read_raw(file(n), field_);
    manifest += n + "," + std::to_string(bytes.size()) + "," + std::to_string(count_lines(bytes)) +
                "," + hex64(fnv1a64(bytes)) + "\n";
  }
  write_file_atomic(file(kManifestName), manifest, field_);
  sync_directory(tmp_);

  if (check_replaceable(&names)) {
    // Swap the new folder and the old one in one step; the old one then sits at tmp_.
    if (::renameat2(AT_FDCWD, tmp_.c_str(), AT_FDCWD, target_.c_str(), RENAME_EXCHANGE) != 0) {
      const int err = errno;
      if (err != EINVAL && err != ENOSYS && err != ENOTSUP) {
        throw OutputError(out_ + ": cannot replace the folder: " + reason(err));
      }
      // No exchange on this file system: move the old folder aside, then the new one in.
      const std::string old = target_ + ".tmp-old-" + std::to_string(::getpid());
      if (std::rename(target_.c_str(), old.c_str()) != 0) {
        throw OutputError(out_ + ": cannot move the old folder aside: " + reason(errno));
      }
      if (std::rename(tmp_.c_str(), target_.c_str()) != 0) {
        const int rename_err = errno;
        if (std::rename(old.c_str(), target_.c_str()) != 0) {
          throw OutputError(out_ + ": cannot rename into place (" + reason(rename_err) +
                            "), and the old folder could not be moved back: it is at " + old);
        }
        throw OutputError(out_ + ": cannot rename into place: " + reason(rename_err));
      }
      fs::remove_all(old, ec);
    } else {
      fs::remove_all(tmp_, ec);
    }
  } else if (std::rename(tmp_.c_str(), target_.c_str()) != 0) {
    throw OutputError(out_ + ": cannot rename into place: " + reason(errno));
  }
  committed_ = true;
  sync_directory(fs::path(target_).parent_path().string());
}

}  // namespace capwatch
