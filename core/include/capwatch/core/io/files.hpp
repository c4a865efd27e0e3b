#pragma once
// The one way capwatch reads and writes whole files and results folders.
//
// Files: writes are atomic: the text goes to a temporary file next to the target, is flushed,
// synced and closed, and only then renamed over it, so a reader (or a crash) never sees half a file.
// Folders (OutputFolder): every file of a results folder is written into a temporary sibling
// folder, which is renamed into place only when all of it is written, under a lock that refuses a
// second writer. Every failure to read or to choose an output throws InputError naming the path and the
// field (the flag or config key that chose the path); a failure to write what was chosen (disk
// full, a closed stream) throws OutputError.

#include <cstdint>
#include <fstream>
#include <iosfwd>
#include <stdexcept>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

/// An output that could not be written: the disk is full, a stream is closed, a rename failed. The
/// CLI prints what() and exits 1. (A bad choice of output, e.g. a missing parent folder, is an
/// InputError: exit 2.)
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Opens a file for reading. Throws InputError(path, field, ...) naming the reason: "is a
/// directory, not a file", or "cannot open file: <strerror>" (missing, unreadable). While an
/// InputRecord is alive on this thread, the file is remembered as an input.
std::ifstream open_input_file(const std::string& path, const std::string& field = "");

/// The inputs of one command. While one is alive on a thread, every regular file open_input_file
/// opens on it is remembered (its device and inode, and its path), and an output that would
/// replace one of them is bad input (InputError naming the output's path and field, exit 2): a
/// file output (check_output_path, so write_file_atomic too) that is the same file, and an
/// OutputFolder whose folder holds one (merge --out onto a shard it merges). The input stays as it
/// was. The CLI holds one for each command it runs (cli::run), and so do the Python bindings that
/// run a command's writing part in-process (the experiment runner and merge), so separate commands
/// in one process never refuse each other's files; a record inside another shares the outer one. The results folder's own manifest, read
/// to decide whether the folder may be replaced, is not an input.
class InputRecord {
 public:
  InputRecord();
  ~InputRecord();
  InputRecord(const InputRecord&) = delete;
  InputRecord& operator=(const InputRecord&) = delete;
};

/// Skips a UTF-8 byte order mark at the current position of `in` (the start of a text file). Every
/// text reader (read_text_file, CsvReader, IniFile) calls this, so a file saved with a BOM reads as
/// the same file without it.
void skip_utf8_bom(std::istream& in);

/// The next line of a text input (without its '\n'), like std::getline, but a line longer than
/// limits::line_bytes is an InputError at source:line_no instead of unbounded memory (a file of
/// NULs, /dev/zero). False at the end of the input. The line readers (CsvReader, IniFile) use it.
bool read_line(std::istream& in, std::string& line, const std::string& source, long line_no);

/// Refuses text that is not UTF-8 (RFC 3629: no overlong forms, no surrogates, at most U+10FFFF) or
/// holds a NUL byte: InputError(path, line of the first bad byte counted from first_line, field).
/// Every text format capwatch reads is UTF-8 (URDF, INI); a NUL or a stray byte would pass into
/// names, and from there into JSON that is not valid UTF-8.
void check_utf8(std::string_view text, const std::string& path, const std::string& field,
                long first_line = 1);

/// The whole file without a leading UTF-8 BOM; throws as open_input_file, on a read error, or when
/// it holds more than limits::input_bytes (so /dev/zero is an error, not a hang).
std::string read_text_file(const std::string& path, const std::string& field = "");

/// The one check of a file output chosen by `field` (a flag, a config key), done by every command
/// before any work or output, and again by write_file_atomic: throws InputError naming the path
/// and `field` unless the path's folder exists and is writable and the path is absent or a regular
/// file (not a folder, a device such as /dev/null or /dev/full, a FIFO or a socket: the atomic
/// write's rename would replace it).
void check_output_path(const std::string& path, const std::string& field);

/// The check of an output written as a stream while a command runs (the service's log): as
/// check_output_path, but a terminal or /dev/null, and a FIFO that a process reads, are outputs
/// too (nothing replaces them), while a folder, a socket, a block device and a FIFO that no process
/// reads (opening it would block until one does) are refused.
void check_stream_output_path(const std::string& path, const std::string& field);

/// Why a file system entry that is not a regular file cannot be read or written as one: "is a
/// directory, not a file" or "is not a regular file (a device, FIFO or socket)".
std::string not_a_regular_file(const std::filesystem::file_status& st);

/// Why an input that a file names cannot be read as a file (input_file_problem).
struct InputFileProblem {
  bool missing = false;  ///< there is no such file (or its folder cannot be searched)
  std::string text;      ///< "no such file", or not_a_regular_file's text
};

/// Why `path` cannot be read as a file; nothing for a regular file, or when its status cannot be
/// read otherwise (the reader then names the error). The one test behind the cell's model and
/// capsule keys, the experiment's cell.file and a URDF's mesh references, each of which names the
/// file where it is referenced rather than leaving the reader to name only the path.
std::optional<InputFileProblem> input_file_problem(const std::string& path);

/// Throws InputError naming `path` and `field` when `path` is a file the command running on this
/// thread has read (InputRecord): for outputs that are not written through check_output_path's
/// writers (a log streamed while the service runs).
void check_not_an_input(const std::string& path, const std::string& field);

/// Writes `text` to `path` atomically (temporary name, then rename). Throws InputError as
/// check_output_path or when the file cannot be created, and OutputError when it cannot be
/// written (disk full) or renamed into place.
void write_file_atomic(const std::string& path, const std::string& text,
                       const std::string& field = "");

/// Creates a folder and its parents; throws InputError naming `field` when it cannot.
void ensure_directory(const std::string& path, const std::string& field = "");

/// Flushes `out` and throws OutputError("<what>: write failed") when the stream is in a failed
/// state (e.g. standard output is /dev/full or closed).
void check_stream(std::ostream& out, const std::string& what);

/// True when `inner` is `outer` or lies below it (both absolute and normalised, e.g. by
/// std::filesystem::weakly_canonical): the containment test of outputs and inputs.
bool path_within(const std::filesystem::path& inner, const std::filesystem::path& outer);

/// 64-bit FNV-1a of `bytes`: the checksum of manifest.csv.
std::uint64_t fnv1a64(std::string_view bytes);

/// "<n> bytes, FNV-1a <16 hex digits>" of `bytes`: how a results folder names the contents of a
/// file it was computed from (the inputs in an experiment's config.ini).
std::string fingerprint(std::string_view bytes);

/// One line of a results folder's manifest.csv.
struct ManifestEntry {
  std::string file;     ///< name inside the folder
  std::uint64_t bytes = 0;
  std::uint64_t lines = 0;  ///< newline characters: a CSV file's rows plus its header line
  std::uint64_t fnv1a64 = 0;
};

/// The name of the manifest every OutputFolder writes last.
inline constexpr const char* kManifestName = "manifest.csv";

/// Reads `dir`/manifest.csv and checks every file it lists (size, line count, checksum) and that
/// every name of `required` is listed. Throws InputError naming the file and what differs (a row
/// deleted or added, a truncated or altered file), or that the manifest is missing.
std::vector<ManifestEntry> verify_manifest(const std::string& dir,
                                           const std::vector<std::string>& required = {});

/// A results folder written all at once. The constructor takes the lock `<out>.capwatch-lock`
/// (flock; a second writer of the same folder gets InputError, exit 2) and creates the empty
/// temporary sibling `<out>.tmp-<pid>`, where the caller writes every file (path()). commit()
/// writes manifest.csv (every regular file: size, lines, FNV-1a), syncs, and renames the temporary
/// folder into place, replacing an existing results folder atomically (RENAME_EXCHANGE where the
/// file system supports it). Without commit() — an error, an exception — the destructor removes the
/// temporary folder and `<out>` stays as it was. An existing `<out>` is replaced only when it is
/// empty, is a results folder of ours (its manifest.csv reads and the folder holds nothing but the
/// regular files it lists), or holds only files named as the ones written now (a results folder
/// from before manifests); any other folder or file is refused (InputError, at construction or at
/// commit), so a mistyped --out never deletes unrelated files.
class OutputFolder {
 public:
  /// names: the files this run will write, when the command knows them before its work; a
  /// results folder from before manifests is then judged against them at construction (before
  /// the work, not only at commit against the names written).
  OutputFolder(const std::string& out, const std::string& field,
               std::vector<std::string> names = {});
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// The temporary folder to write into.
  const std::string& path() const { return tmp_; }
  /// path() + "/" + name.
  std::string file(const std::string& name) const { return tmp_ + "/" + name; }
  /// Writes the manifest and renames the folder into place; throws OutputError on failure (the
  /// temporary folder is then removed, `<out>` is unchanged).
  void commit();

 private:
  [[noreturn]] void refuse_foreign(const std::string& entry) const;
  /// False when the target does not exist; true when it is a results folder that may be replaced
  /// (with `written`, the file names of this run, at commit); else throws naming what is foreign.
  bool check_replaceable(const std::vector<std::string>* written) const;

  std::string out_;    // as the user wrote it, for messages
  std::string field_;
  std::string target_; // normalized absolute path of <out>
  std::string tmp_;
  std::string lock_path_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

}  // namespace capwatch
