#include "fuzz_support.hpp"

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

namespace capwatch::fuzz {
namespace {

namespace fs = std::filesystem;

void remove_scratch();

std::string make_scratch() {
  const char* tmp = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp && *tmp ? tmp : "/tmp") + "/capwatch-fuzz-XXXXXX";
  if (mkdtemp(pattern.data()) == nullptr) fail("cannot create a scratch folder in " + pattern);
  const fs::path dir(pattern);
  const fs::path data = fs::path(CAPWATCH_SOURCE_DIR) / "data";
  fs::create_directories(dir / "robots");
  fs::create_directories(dir / "cells");
  fs::create_directories(dir / "pairs");
  for (const char* f : {"robots/irb120.urdf", "robots/irb120.capsules.ini", "robots/irb120_dh.ini",
                        "robots/irb120_with_base.capsules.ini", "cells/two_irb120.ini",
                        "pairs/demo.csv"}) {
    fs::copy_file(data / f, dir / f);
  }
  std::atexit(remove_scratch);
  return dir.string();
}

void remove_scratch() {
  std::error_code ec;
  fs::remove_all(scratch_dir(), ec);
}

}  // namespace

const std::string& scratch_dir() {
  // Never destroyed: remove_scratch runs at exit, after the destructors of function statics.
  static const std::string* const dir = new std::string(make_scratch());
  return *dir;
}

std::string write_scratch(const std::string& name, std::string_view bytes) {
  const std::string path = scratch_dir() + "/" + name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) fail("cannot write " + path);
  return path;
}

void fail(const std::string& what) {
  std::fprintf(stderr, "capwatch fuzz: invariant broken: %s\n", what.c_str());
  std::abort();
}

}  // namespace capwatch::fuzz
