// Test support: runs the handtrack program as a user would, with its output captured.
#pragma once
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "temp_dir.hpp"

namespace handtrack::testing {

inline std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

struct CliRun {
  int exitCode = -1;  // -1: ended by a signal
  std::string out, err;
};

// `handtrack ARGS` through the shell (ARGS may hold quotes and environment is inherited),
// stdout and stderr kept in files in `dir`.
inline CliRun runCli(const std::string& args, const std::string& dir) {
  const std::string o = dir + "/stdout.txt", e = dir + "/stderr.txt";
  const int status = std::system(("'" + std::string(HANDTRACK_BINARY) + "' " + args + " >'" + o + "' 2>'" + e + "'").c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, readFile(o), readFile(e)};
}
inline CliRun runCli(const std::string& args, const TempDir& dir) { return runCli(args, dir.path()); }

}  // namespace handtrack::testing
