// The table of subcommands. Each command lives in its own cmd_<name>.cpp.
#include "cli.hpp"

namespace capwatch::cli {

int cmd_backends(const std::vector<std::string>& args, Io io);
int cmd_pair(const std::vector<std::string>& args, Io io);
int cmd_pairs(const std::vector<std::string>& args, Io io);
int cmd_fk(const std::vector<std::string>& args, Io io);
int cmd_candidates(const std::vector<std::string>& args, Io io);
int cmd_cell(const std::vector<std::string>& args, Io io);
int cmd_fit_radii(const std::vector<std::string>& args, Io io);
int cmd_accuracy(const std::vector<std::string>& args, Io io);
int cmd_trajectory(const std::vector<std::string>& args, Io io);
int cmd_replay(const std::vector<std::string>& args, Io io);
int cmd_evaluate(const std::vector<std::string>& args, Io io);
int cmd_experiment(const std::vector<std::string>& args, Io io);
int cmd_merge(const std::vector<std::string>& args, Io io);
int cmd_watchdog(const std::vector<std::string>& args, Io io);
int cmd_stream(const std::vector<std::string>& args, Io io);

const std::vector<Command>& commands() {
  static const std::vector<Command> table{
      {"backends", "list the compiled distance backends with their library versions", cmd_backends},
      {"pair", "distance between two capsules given on the command line (JSON)", cmd_pair},
      {"pairs", "distances for every row of a pair CSV file (CSV)", cmd_pairs},
      {"fk", "forward kinematics of a robot model: joint origins, axes, flange, capsules (JSON)",
       cmd_fk},
      {"candidates", "candidate pairs of a cell, counted after each pruning stage", cmd_candidates},
      {"cell", "generate a cell of N identical robots in a ring or a line, and its candidates",
       cmd_cell},
      {"fit-radii", "capsule radii enclosing a URDF's collision meshes (CSV)", cmd_fit_radii},
      {"accuracy", "every backend against reference on seeded pair sets (Markdown)", cmd_accuracy},
      {"trajectory", "generate a seeded random joint-space trajectory of a cell (CSV)",
       cmd_trajectory},
      {"replay", "run the watchdog on a trajectory and judge it against the ground truth",
       cmd_replay},
      {"evaluate", "many trajectories x backends x criteria x skip policies: does it stop in time?",
       cmd_evaluate},
      {"experiment", "run an experiment config: sweeps, metrics, tables (capwatch experiment --help)",
       cmd_experiment},
      {"merge", "combine the shard folders of one experiment into the result of a single run",
       cmd_merge},
      {"watchdog", "the watchdog as a TCP service: joint states in, GO/STOP out, fail-safe",
       cmd_watchdog},
      {"stream", "send one robot's columns of a trajectory to the service in real time",
       cmd_stream},
  };
  return table;
}

}  // namespace capwatch::cli
