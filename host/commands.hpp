// The subcommands of the `handtrack` program. Each returns the process exit code; bad input
// arrives as handtrack::Error and is reported once, in main().
#pragma once
#include <CLI/CLI.hpp>

namespace handtrack::cli {

void addSynthCommand(CLI::App& app);
void addTrackCommand(CLI::App& app);
void addEvalCommand(CLI::App& app);
void addDevicesCommand(CLI::App& app);
void addDemoCommand(CLI::App& app);

}  // namespace handtrack::cli
