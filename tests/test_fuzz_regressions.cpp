// Every input the fuzzers once crashed on (fuzz/regressions/TARGET/) and every seed
// (fuzz/corpus/TARGET/) replayed through the fuzz targets in the ordinary build: each parser
// must end in its result or a handtrack::Error, never another exception.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "fuzz_targets.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/common/text_files.hpp"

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

// The text OpenCV 4.6's YAML parser looped on (each found by fuzzing, shortened by libFuzzer)
// is refused before OpenCV sees it, naming the source and the line; the shapes the project's
// files use pass.
TEST(YamlText, RefusesWhatOpenCvLoopsOnAndPassesTheProjectsShapes) {
  struct Bad {
    std::string text, line, why;
  };
  const std::vector<Bad> bad = {
      {"%YAML:1.\n---%YAM:1\nim\n-3\n", "line 2", "after the document marker"},
      {"%YAML:1.0\n---\nim\n", "line 3", "neither 'key: value' nor '- item'"},
      {"%YAML:1.0\n---\na: 1\n-3\n", "line 4", "neither"},
      {"%YAML:1.0\n---\n# c -0.25, 1.45]\n    abd: [-.35, 0.35]\n  ., -38.6, 7.6]\n", "line 5", "closes nothing"},
      {"%YAML:1.0\n---\n    abd: [-.35, 0.35]\n  ., -38.6, 7.6\n", "line 4", "no enclosing level"},
      {"%YAML:1.0\n---\nabd: [-.35, 0.35]\n., -38.6, 7.6\n", "line 4", "neither"},
      {"%YAML:1.0\x7fte.\n  iterations_e: 1\n", "line 1", "control character"},
      {"%YAML:1.0 x\n---\n", "line 1", "after the %YAML version"},
      {"%YAML:1.0\n---\na: 1\n---\nb: 2\n", "line 4", "a second document"},
      {"%YAML:1.0\n---\n: d\n", "line 3", "a value without a key"},
      {"%YAML:1.0\n---\na: [1, 2\n", "line 3", "never closed"},
      {"%YAML:1.0\n---\na: 1]\n", "line 3", "closes nothing"},
      {"%YAML:1.0\n---\na: 1\n%TAG x\n", "line 4", "directive"},
      {std::string("%YAML:1.0\n---\na: 1\n  ") + '\x01' + "\n", "line 4", "control character"},
      {"%YAML:1.0\n---\n# G\n    min_deg: on\nB  - name: index_J2\n    s: c\n", "line 5", "no enclosing level"},
      {"%YAML:1.0\n---\na:\n    b: 1\n  c: 2\n", "line 5", "no enclosing level"},
      {"%YAML:1.0\n---\na:\n\tb: 1\n", "line 4", "tab in the indentation"},
  };
  for (const Bad& b : bad) {
    try {
      handtrack::checkYamlText(b.text, "f.yml");
      ADD_FAILURE() << "accepted: " << b.text;
    } catch (const handtrack::Error& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("f.yml"), std::string::npos) << m;
      EXPECT_NE(m.find(b.line), std::string::npos) << m;
      EXPECT_NE(m.find(b.why), std::string::npos) << m;
    }
  }
  const std::vector<std::string> good = {
      "%YAML:1.0\n---\n# comment\nimage_width: 640\nM1: !!opencv-matrix\n   rows: 3\n   data: [ 1., 0.,\n       2., 3. ]\n",
      "%YAML:1.0\n---\nname: \"a: b # not a comment\"\nlist:\n  - name: j0\n    gain: 1.0  # trailing comment\n  -\n    name: j1\n",
      "%YAML 1.0\n---\nfingers:\n  - { mcp: [1, 2, 3], radii: [9.4,\n      8.5] }\n",
      "a: 1\nb:\n  c: 'it''s: fine'\n",
      "%YAML:1.0\r\n---\r\nk: v\r\n",
  };
  for (const std::string& g : good) EXPECT_NO_THROW(handtrack::checkYamlText(g, "f.yml")) << g;
}
