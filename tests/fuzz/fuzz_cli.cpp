// The command line in-process (cli::run, what main() calls): the input is argv, one argument per
// line. Any argv ends with exit 0, or exit 2 and exactly one line on stderr (no arguments at all:
// the usage on stderr, exit 2); never a crash, an uncaught exception or exit 1 (an internal error).
//
// Bounded and contained by construction: the working directory is the scratch folder; an argument
// that could name a path outside it (an absolute path, "..", a '/' after anything but a letter or
// digit) or standard input ("-") skips the input; and only the commands that
// do a bounded amount of work run with arbitrary flags (backends, pair, pairs, fk); every other
// command runs only as `<command> --help`. So a run writes nowhere but the scratch folder and does
// no long computation.
#include "fuzz_support.hpp"

#include "cli.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

namespace {

constexpr std::size_t kMaxArgs = 12;
constexpr std::size_t kMaxArgBytes = 256;

std::vector<std::string> split_lines(std::string_view text) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= text.size()) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    out.emplace_back(text.substr(start, end - start));
    start = end + 1;
  }
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}

// A relative path below the working directory ("robots/irb120.urdf"), or no path at all.
bool stays_inside(const std::string& a) {
  if (a == "-" || a.find("..") != std::string::npos) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i] == '/' && (i == 0 || !std::isalnum(static_cast<unsigned char>(a[i - 1])))) return false;
  }
  return true;
}

bool allowed(const std::vector<std::string>& args) {
  if (args.size() > kMaxArgs) return false;
  for (const std::string& a : args) {
    if (a.size() > kMaxArgBytes || !stays_inside(a)) return false;
  }
  if (args.empty()) return true;
  static const std::array<std::string_view, 4> bounded{"backends", "pair", "pairs", "fk"};
  if (std::find(bounded.begin(), bounded.end(), args[0]) != bounded.end()) return true;
  for (const capwatch::cli::Command& c : capwatch::cli::commands()) {
    if (args[0] == c.name) return args.size() == 2 && (args[1] == "--help" || args[1] == "-h");
  }
  return true;  // not a command: the top-level usage, --version or the unknown-command error
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (chdir(capwatch::fuzz::scratch_dir().c_str()) != 0) capwatch::fuzz::fail("cannot chdir");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  const std::vector<std::string> args = split_lines(fuzz::as_text(data, size));
  if (!allowed(args)) return 0;
  std::ostringstream out, err;
  const int rc = cli::run(args, {out, err});
  const std::string e = err.str();
  if (args.empty()) {
    fuzz::check(rc == cli::kExitBadInput && e.rfind("capwatch", 0) == 0,
                "no arguments: not the usage on stderr with exit 2");
  } else if (rc == cli::kExitBadInput) {
    fuzz::check(!e.empty() && e.back() == '\n' && e.find('\n') == e.size() - 1,
                "exit 2 without exactly one line on stderr");
  } else {
    fuzz::check(rc == cli::kExitOk, "exit code other than 0 or 2 (an internal error)");
  }
  return 0;
}
