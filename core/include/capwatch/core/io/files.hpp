#pragma once
// The one way capwatch reads and writes whole files. Writes are atomic: the text goes to a temporary
// file next to the target, is flushed and closed, and only then renamed over it, so a reader (or a
// crash) never sees half a file. Every failure throws InputError naming the path and the field (the
// flag or config key that chose the path).

#include <string>

namespace capwatch {

/// The whole file; throws InputError(path, field, "cannot open file") or "is a directory".
std::string read_text_file(const std::string& path, const std::string& field = "");

/// Writes `text` to `path` atomically (temporary name, then rename). Throws InputError on any
/// failure: the folder is missing, the disk is full, the rename fails.
void write_file_atomic(const std::string& path, const std::string& text,
                       const std::string& field = "");

/// Creates a folder and its parents; throws InputError naming `field` when it cannot.
void ensure_directory(const std::string& path, const std::string& field = "");

}  // namespace capwatch
