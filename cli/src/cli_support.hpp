#pragma once
// Shared plumbing for subcommands: option parsing with --help, and the bad-input exit path.

#include "capwatch/core/limits.hpp"
#include "cli.hpp"

#include "capwatch/core/registry.hpp"

#include <boost/program_options.hpp>

#include <functional>
#include <initializer_list>
#include <string>
#include <vector>

namespace capwatch::cli {

namespace po = boost::program_options;

/// Parses `args` against `desc` (plus --help) into `vm`; positional arguments are rejected.
/// Returns false when --help was given (usage has been printed to io.out).
/// Throws InputError for unknown options, missing values and bad values. `hidden` options (when
/// given) are accepted but not listed in the help.
bool parse_options(const std::vector<std::string>& args, po::options_description& desc,
                   const std::string& usage, po::variables_map& vm, Io io,
                   const po::options_description* hidden = nullptr);

/// InputError(--flag, what) when the string flag was given as "" ("empty file name" for a file).
void check_not_empty(const po::variables_map& vm, const char* flag, const char* what);

/// The value of the integer flag --<flag> (declared as po::value<std::string>, so that "-1" is not
/// wrapped into a huge unsigned number), checked against `limit`.
std::int64_t integer_flag(const po::variables_map& vm, const char* flag, const Limit& limit);
/// The value of the number flag --<flag> (po::value<double>), checked against `limit`.
double number_flag(const po::variables_map& vm, const char* flag, const Limit& limit);
/// " (limit NAME = [min, max])", for the help line of a flag.
std::string limit_help(const Limit& limit);

/// Declares --force: write an output estimated above limits::output_bytes.
void add_force_flag(po::options_description& d);
/// check_output_size with the --force flag (when declared) and `what` naming the output.
void check_output(const po::variables_map& vm, double estimated_bytes, const std::string& what);
/// check_output_path (core/io/files.hpp) of the file each of `flags` names, when given: called at
/// the start of every command that writes a file chosen by a flag, before any work or output.
void check_output_files(const po::variables_map& vm, std::initializer_list<const char*> flags);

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
/// Prints `text`, when not empty, as one line "capwatch <command>: note: <text>" on io.err: what a
/// command says of its input without refusing it.
void note(Io io, const char* command, const std::string& text);
/// A watchdog that runs on (the service, Python's CellWatchdog) runs no backend that could take it
/// down: throws InputError (--backend) when `backend` is not crash-safe and `guard` runs it
/// unguarded. `runtime` names what would go down. Throws the listing error for an unknown backend.
void refuse_unguarded(const Registry& registry, const std::string& backend, GuardMode guard,
                      const std::string& runtime);

/// What a watchdog that runs on (the service, Python's CellWatchdog) says of its backend before
/// it starts: the backend's measured caveat (BackendInfo::watchdog_caveat: paper, fcl-gjk,
/// libccd), so that its GO is that backend's and not a guarantee, and which solver is; empty for
/// every other backend.
std::string runtime_backend_note(const Registry& registry, const std::string& backend);

}  // namespace capwatch::cli
