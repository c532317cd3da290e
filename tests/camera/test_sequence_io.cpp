#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "handtrack/common/errors.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "temp_dir.hpp"

using namespace handtrack;

namespace {
// A folder of this process's own: two runs of the suite at once must not share files.
std::string tempFile(const std::string& name) {
  static const handtrack::testing::TempDir dir("handtrack_test_sequence_io");
  return dir.file(name);
}
}  // namespace

TEST(SequenceIo, FrameRecordRoundTrip) {
  FrameRecord r;
  r.frame = 7;
  r.timeMs = 233.3;
  for (int i = 0; i < kStateDim; ++i) r.state[i] = 0.1 * i - 0.3;
  for (int k = 0; k < kNumKeypoints; ++k) r.keypoints[k] = {1.0 * k, -2.0 * k, 400.0 + k};
  r.valid = false;
  r.phase = "change";
  r.fromPosture = 2;
  r.toPosture = 5;
  r.extra["quality"] = {{"ess", 123.0}};
  const std::string path = tempFile("roundtrip.jsonl");
  {
    JsonLinesWriter w(path);
    w.write(toJson(r));
    w.write(toJson(r));
  }
  const auto back = readJsonLines(path);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[1].frame, 7);
  EXPECT_EQ(back[1].state, r.state);
  EXPECT_EQ(back[1].keypoints[20], r.keypoints[20]);
  EXPECT_FALSE(back[1].valid);
  EXPECT_EQ(back[1].phase, "change");
  EXPECT_EQ(back[1].toPosture, 5);
  EXPECT_DOUBLE_EQ(back[1].extra["quality"]["ess"].get<double>(), 123.0);
  // The state uses the names of DESIGN.md.
  EXPECT_TRUE(toJson(r)["state"].contains("little_abd"));
}

TEST(SequenceIo, BadLinesNameFileLineAndKey) {
  const std::string path = tempFile("bad.jsonl");
  auto errorFor = [&](const std::string& content) {
    std::ofstream(path) << content;
    try {
      readJsonLines(path);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  FrameRecord r;
  const std::string good = toJson(r).dump();
  EXPECT_NE(errorFor(good + "\n{not json\n").find(path + ":2: not valid JSON"), std::string::npos);
  nlohmann::json j = toJson(r);
  j["state"].erase("ring_flex");
  EXPECT_NE(errorFor(j.dump() + "\n").find(":1: key 'state.ring_flex'"), std::string::npos);
  j = toJson(r);
  j["keypoints_mm"].erase(3);
  EXPECT_NE(errorFor(j.dump() + "\n").find("key 'keypoints_mm'"), std::string::npos);
  EXPECT_NE(errorFor("").find(""), std::string::npos);
  EXPECT_THROW(readJsonLines("/nonexistent/x.jsonl"), Error);
}

TEST(SequenceIo, KeypointOnlyRecordsHaveNoState) {
  // Real ground truth (e.g. the Stereo Hand Pose Benchmark) has keypoints but no model state.
  nlohmann::json j = toJson(FrameRecord{});
  j.erase("state");
  const FrameRecord r = frameRecordFromJson(j, "stb.jsonl:1");
  EXPECT_FALSE(r.hasState);
  EXPECT_FALSE(toJson(r).contains("state"));
  EXPECT_TRUE(frameRecordFromJson(toJson(FrameRecord{}), "x:1").hasState);
}

// The state has 17 keys with the thumb tracked, the paper's 14 with it fixed; a reader takes
// either (the thumb's three all together or not at all).
TEST(SequenceIo, StateOfFourteenOrSeventeenDof) {
  FrameRecord r;
  for (int i = 0; i < kStateDim; ++i) r.state[i] = 0.1 * i - 0.3;
  EXPECT_EQ(toJson(r)["state"].size(), 17u);
  EXPECT_TRUE(toJson(r)["state"].contains("thumb_mcp_flex"));
  r.stateDim = kPaperStateDim;
  const nlohmann::json j = toJson(r);
  EXPECT_EQ(j["state"].size(), 14u);
  EXPECT_FALSE(j["state"].contains("thumb_cmc_abd"));
  const FrameRecord back = frameRecordFromJson(j, "x.jsonl:1");
  EXPECT_EQ(back.stateDim, kPaperStateDim);
  EXPECT_EQ(back.state.head<kPaperStateDim>(), r.state.head<kPaperStateDim>());
  EXPECT_EQ(back.state[kThumbMcpFlex], 0.0);
  nlohmann::json partial = toJson(FrameRecord{});
  partial["state"].erase("thumb_mcp_flex");
  try {
    frameRecordFromJson(partial, "x.jsonl:2");
    FAIL() << "a thumb with two of its three DOF was read";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("x.jsonl:2: key 'state.thumb_mcp_flex'"), std::string::npos) << e.what();
  }
}
