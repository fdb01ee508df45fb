#pragma once
// The ferroclimb program's subcommands. Each add*Command registers one CLI11 subcommand whose
// callback does the work; errors leave as InputError (exit 2) or RunError (exit 1) and main()
// reports them.

#include <CLI/CLI.hpp>
#include <string>

namespace ferroclimb::apps {

/// Where the program finds its stored data (config/, datasets/scenes/): the source tree for a
/// build-tree binary, share/ferroclimb for an installed one, or $FERROCLIMB_DATA_DIR.
std::string dataDir();
/// The default robot configuration file.
std::string defaultRobotConfig();
/// A scene argument: a path, or the name of a stored scene ("wall_to_ceiling").
std::string resolveScene(const std::string& scene);

void addDatasetCommand(CLI::App& app);
void addPerceiveCommand(CLI::App& app);
void addMapCommand(CLI::App& app);
void addRunCommand(CLI::App& app);
void addPlanCommand(CLI::App& app);
void addBenchCommand(CLI::App& app);
void addSimCommand(CLI::App& app);
void addClimbCommand(CLI::App& app);

}  // namespace ferroclimb::apps
