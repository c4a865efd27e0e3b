#pragma once
// Shared plumbing for subcommands: option parsing with --help, and the bad-input exit path.

#include "cli.hpp"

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

}  // namespace capwatch::cli
