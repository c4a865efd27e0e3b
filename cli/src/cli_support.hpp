#pragma once
// Shared plumbing for subcommands: option parsing with --help, and the bad-input exit path.

#include "cli.hpp"

#include "capwatch/core/registry.hpp"

#include <boost/program_options.hpp>

#include <functional>
#include <string>
#include <vector>

namespace capwatch::cli {

namespace po = boost::program_options;

/// Parses `args` against `desc` (plus --help) into `vm`; positional arguments are rejected.
/// Returns false when --help was given (usage has been printed to io.out).
/// Throws InputError for unknown options, missing values and bad values.
bool parse_options(const std::vector<std::string>& args, po::options_description& desc,
                   const std::string& usage, po::variables_map& vm, Io io);

/// Runs `body`, turning InputError (and Boost option errors) into one line on stderr and exit 2,
/// and an output that could not be written (OutputError: disk full, closed stdout; io.out is
/// flushed and checked after `body`) or any other exception into one line and exit 1.
int guarded(const char* command, Io io, const std::function<int()>& body);

/// --guard auto|on|off (default auto) and --guard-timeout S: the guarded mode of the backend
/// (docs/backends.md, "Guarded mode"). timeout_help says what the default time box is.
void add_guard_flags(po::options_description& desc, const std::string& timeout_help);
/// Reads the flags of add_guard_flags into options (guard_timeout_s only when --guard-timeout was
/// given). Throws InputError for an unknown mode or a time box outside its limits.
void read_guard_flags(const po::variables_map& vm, BackendOptions& options);

}  // namespace capwatch::cli
