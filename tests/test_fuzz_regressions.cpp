// Every input the fuzzers once crashed on (fuzz/regressions/TARGET/) and every seed
// (fuzz/corpus/TARGET/) replayed through the fuzz targets in the ordinary build: each parser
// must end in its result or a handtrack::Error, never another exception.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "fuzz_targets.hpp"
#include "handtrack/errors.hpp"

namespace {

namespace fs = std::filesystem;
using handtrack::fuzz::Target;

std::string readAll(const fs::path& p) {
  std::string bytes(fs::file_size(p), '\0');
  std::ifstream(p, std::ios::binary).read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return bytes;
}

// Replays every file under fuzz/KIND/TARGET/; returns how many there were.
int replay(const std::string& kind) {
  int files = 0;
  for (const Target& t : handtrack::fuzz::targets()) {
    const fs::path dir = fs::path(HANDTRACK_SOURCE_DIR) / "fuzz" / kind / t.name;
    if (!fs::is_directory(dir)) continue;
    for (const auto& e : fs::directory_iterator(dir)) {
      const std::string bytes = readAll(e.path());
      EXPECT_EQ(handtrack::fuzz::check(t, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size()), "")
          << e.path();
      ++files;
    }
  }
  return files;
}

TEST(FuzzRegressions, EveryInputThatOnceCrashedEndsInOurError) {
  EXPECT_GE(replay("regressions"), 10);  // the findings of the fuzzing runs so far
}

TEST(FuzzRegressions, EverySeedKeepsTheContract) {
  EXPECT_GE(replay("corpus"), static_cast<int>(handtrack::fuzz::targets().size()));
}

TEST(FuzzRegressions, EveryTargetHasSeeds) {
  for (const Target& t : handtrack::fuzz::targets())
    EXPECT_TRUE(fs::is_directory(fs::path(HANDTRACK_SOURCE_DIR) / "fuzz" / "corpus" / t.name)) << t.name;
}

TEST(FuzzRegressions, AForeignExceptionIsAFinding) {
  const Target throwsForeign{"foreign", [](const std::string&) { throw std::length_error("basic_string"); }};
  const Target throwsOurs{"ours", [](const std::string&) { throw handtrack::Error("x: bad"); }};
  const uint8_t byte = 0;
  EXPECT_NE(handtrack::fuzz::check(throwsForeign, &byte, 1), "");
  EXPECT_EQ(handtrack::fuzz::check(throwsOurs, &byte, 1), "");
}

}  // namespace
