#include "cli_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/parse.hpp"

#include <ostream>

namespace capwatch::cli {

bool parse_options(const std::vector<std::string>& args, po::options_description& desc,
                   const std::string& usage, po::variables_map& vm, Io io,
                   const po::options_description* hidden) {
  desc.add_options()("help,h", "print this help and exit");
  check_command_line(args);
  try {
    // Plain arguments are collected into a hidden option and refused by name, not silently dropped.
    po::options_description all;
    all.add(desc);
    if (hidden) all.add(*hidden);
    all.add_options()("capwatch-positional",
                                po::value<std::vector<std::string>>()->multitoken(), "");
    po::positional_options_description positional;
    positional.add("capwatch-positional", -1);
    // No abbreviations: a flag is spelt in full (Boost would take --back for --backend, and a
    // prefix of two flags for the one it happens to match).
    const po::parsed_options parsed = po::command_line_parser(args)
                                          .options(all)
                                          .positional(positional)
                                          .style(command_line_style())
                                          .run();
    po::store(parsed, vm);
    // Boost reads a number flag with its own conversion, which takes 1e-400 as 0 (--response-time
    // 1e-400 ran with t_r = 0): every number flag's text also goes through the number reader of
    // every file, which refuses a value out of the range of a double.
    for (const po::option& o : parsed.options) {
      if (o.value.empty() || !vm.count(o.string_key) ||
          vm[o.string_key].value().type() != typeid(double)) {
        continue;
      }
      parse_double(o.value.back(), {"--" + o.string_key, 0, ""}, /*allow_non_finite=*/true);
    }
    if (vm.count("capwatch-positional")) {
      throw_unexpected_argument(vm["capwatch-positional"].as<std::vector<std::string>>().front());
    }
    if (vm.count("help")) {
      io.out << usage << "\n\n" << desc << "\n";
      return false;
    }
    po::notify(vm);
  } catch (const po::error& e) {
    throw_options_error(e.what());
  }
  // An input file flag given as "" names no file: said with the flag, not by the reader later.
  // (--robot is a model file in fk, which checks it so, and a robot's name in stream.)
  for (const char* flag : {"cell", "trajectory", "input", "model", "capsules", "config", "urdf", "in"}) {
    check_not_empty(vm, flag, "empty file name");
  }
  return true;
}

void check_not_empty(const po::variables_map& vm, const char* flag, const char* what) {
  if (!vm.count(flag) || vm[flag].defaulted()) return;
  const auto* text = boost::any_cast<std::string>(&vm[flag].value());
  if (text != nullptr && text->empty()) throw InputError(std::string("--") + flag, what);
}

std::int64_t integer_flag(const po::variables_map& vm, const char* flag, const Limit& limit) {
  const std::string name = std::string("--") + flag;
  return parse_limited_integer(vm[flag].as<std::string>(), limit, {name, 0, ""});
}

double number_flag(const po::variables_map& vm, const char* flag, const Limit& limit) {
  return check_limit(vm[flag].as<double>(), limit, {std::string("--") + flag, 0, ""});
}

std::string limit_help(const Limit& limit) {
  return " (limit " + std::string(limit.name) + " = " + range_text(limit) + ")";
}

void add_force_flag(po::options_description& d) {
  d.add_options()("force", po::bool_switch(),
                  ("write the output even when it is estimated above the limit output_bytes = " +
                   range_text(limits::output_bytes))
                      .c_str());
}

void check_output(const po::variables_map& vm, double estimated_bytes, const std::string& what) {
  check_output_size(estimated_bytes, vm.count("force") && vm["force"].as<bool>(), what);
}

void check_output_files(const po::variables_map& vm, std::initializer_list<const char*> flags) {
  for (const char* flag : flags) {
    if (vm.count(flag)) check_output_path(vm[flag].as<std::string>(), std::string("--") + flag);
  }
}

int guarded(const char* command, Io io, const std::function<int()>& body) {
  try {
    const int rc = body();
    // The command's output is part of its result: a full disk or a closed stdout is an error.
    check_stream(io.out, "standard output");
    return rc;
  } catch (const OutputError& e) {
    io.err << "capwatch " << command << ": " << e.what() << "\n";
    return kExitFailure;
  } catch (const InputError& e) {
    io.err << "capwatch " << command << ": " << e.what() << "\n";
    return kExitBadInput;
  } catch (const po::error& e) {
    io.err << "capwatch " << command << ": options: " << options_error_message(e.what()) << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    io.err << "capwatch " << command << ": internal error: " << e.what() << "\n";
    return kExitFailure;
  }
}

void add_guard_flags(po::options_description& desc, const std::string& timeout_help) {
  desc.add_options()(
      "guard", po::value<std::string>()->default_value("auto"),
      "auto|on|off: run the backend in a worker process with a time box, so that a library "
      "crash, abort or spin fails the query instead of the process (auto: the backends that are "
      "not crash-safe, capwatch backends lists which)")(
      "guard-timeout", po::value<double>(),
      (timeout_help + limit_help(limits::guard_timeout)).c_str());
}

void read_guard_flags(const po::variables_map& vm, BackendOptions& options) {
  const std::string mode = vm["guard"].as<std::string>();
  const std::optional<GuardMode> m = guard_mode_from_string(mode);
  if (!m) throw InputError("--guard", "must be auto, on or off, got " + quoted_excerpt(mode));
  options.guard = *m;
  if (vm.count("guard-timeout")) {
    options.guard_timeout_s = vm["guard-timeout"].as<double>();
    check_guard_timeout(options.guard_timeout_s);
  }
}

void note(Io io, const char* command, const std::string& text) {
  if (!text.empty()) io.err << "capwatch " << command << ": note: " << text << '\n';
}

std::string runtime_backend_note(const Registry& registry, const std::string& backend) {
  const std::string& caveat = registry.info(backend).watchdog_caveat;
  if (caveat.empty()) return "";
  return "backend " + backend + ": " + caveat +
         "; exact is the solver whose answers the tests hold to the reference";
}

void refuse_unguarded(const Registry& registry, const std::string& backend, GuardMode guard,
                      const std::string& runtime) {
  const BackendInfo& info = registry.info(backend);
  if (info.crash_safe || runs_guarded(info, guard)) return;
  throw InputError("--backend",
                   "backend " + quoted_excerpt(info.name) + " is not crash-safe (" + info.library +
                       " can abort, fault or spin on some inputs, which would take " + runtime +
                       " down) and --guard " + std::string(to_string(guard)) +
                       " runs it unguarded: use --guard auto or --guard on, or a crash-safe "
                       "backend (capwatch backends, last column)");
}

}  // namespace capwatch::cli
