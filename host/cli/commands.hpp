// The subcommands of the `handtrack` program. Each returns the process exit code; bad input
// arrives as handtrack::Error and is reported once, in main().
#pragma once
#include <CLI/CLI.hpp>
#include <memory>
#include <string>
#include <vector>

#include "handtrack/camera/stereo_source.hpp"

namespace handtrack::cli {

// Where stereo frames come from, as `track` and `record` take it.
struct InputOptions {
  std::string sequence, left, right, sbs;
  std::vector<int> cameras;
  double cameraTimeoutS = 5.0;
};
void addInputOptions(CLI::App* cmd, InputOptions& in);
// The source the options name; throws handtrack::Error when they name none.
std::unique_ptr<StereoSource> openInput(const InputOptions& in);
// The bounded wait for a frame to give readAhead(): live cameras may stall, files never do.
int liveTimeoutMs(const InputOptions& in);
// Refuses a file that cannot be written before any work is done.
void checkWritable(const std::string& path, const std::string& what);

void addSynthCommand(CLI::App& app);
void addTrackCommand(CLI::App& app);
void addEvalCommand(CLI::App& app);
void addDevicesCommand(CLI::App& app);
void addDemoCommand(CLI::App& app);
void addCalibrateCommand(CLI::App& app);
void addRecordCommand(CLI::App& app);

}  // namespace handtrack::cli
