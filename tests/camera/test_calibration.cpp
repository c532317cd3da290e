// `handtrack calibrate` and `handtrack record`: the program calibrates OpenCV's own sample
// chessboard pairs as its stereo_calib sample did, says what is wrong with bad input, and
// records sequences that track exactly as their source does.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "handtrack/common/errors.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/camera/stereo_calibration.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/camera/stereo_source.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "cli_run.hpp"
#include "temp_dir.hpp"

using namespace handtrack;
namespace fs = std::filesystem;
using handtrack::testing::CliRun;
using handtrack::testing::readFile;
using handtrack::testing::runCli;
using handtrack::testing::TempDir;

namespace {

const std::string kSamples = std::string(HANDTRACK_TEST_DATA_DIR) + "/opencv_stereo_calib";
const std::string kImages = kSamples + "/images";

// What OpenCV 4.6's stereo_calib wrote for the sample pairs (T in squares).
struct Reference {
  cv::Matx33d M1, M2;
  cv::Vec3d T;
};
Reference stereoCalibReference() {
  Reference r;
  cv::FileStorage in(kSamples + "/generated_by_stereo_calib_4.6.0/intrinsics.yml", cv::FileStorage::READ);
  cv::FileStorage ex(kSamples + "/generated_by_stereo_calib_4.6.0/extrinsics.yml", cv::FileStorage::READ);
  cv::Mat m1, m2, t;
  in["M1"] >> m1;
  in["M2"] >> m2;
  ex["T"] >> t;
  r.M1 = cv::Matx33d(m1);
  r.M2 = cv::Matx33d(m2);
  r.T = cv::Vec3d(t.reshape(1, 3));
  return r;
}

void expectNear3Percent(double got, double want, const char* what) {
  EXPECT_NEAR(got, want, 0.03 * std::abs(want)) << what;
}

// Copies pairs `first`..`last` (their numbers in the sample names) into DIR/left*.jpg, right*.
void copyPairs(const TempDir& tmp, int first, int last) {
  for (int i = first; i <= last; ++i) {
    char n[8];
    std::snprintf(n, sizeof(n), "%02d", i);
    for (const char* v : {"left", "right"}) {
      const fs::path src = fs::path(kImages) / (std::string(v) + n + ".jpg");
      if (fs::exists(src)) fs::copy_file(src, tmp.path(std::string(v) + n + ".jpg"));
    }
  }
}

// A synthetic sequence (the default camera, 640×480, as the sample pairs are).
void renderSequence(const std::string& dir, int frames, uint64_t seed) {
  SynthOptions so;
  so.outDir = dir;
  so.frames = frames;
  so.seed = seed;
  writeSyntheticSequence(so, HandModel::defaultModel(), defaultSyntheticCamera());
}

std::string calibrateArgs(const std::string& dir, const std::string& board, const std::string& out) {
  return "calibrate --left '" + dir + "/left*.jpg' --right '" + dir + "/right*.jpg' --board " + board +
         " --square-size 25 --out '" + out + "'";
}

}  // namespace

TEST(Calibrate, SamplePairsGiveWhatOpenCvsStereoCalibWrote) {
  TempDir tmp("handtrack_calibrate");
  const std::string out = tmp.path("calib.yml");
  const CliRun r = runCli(calibrateArgs(kImages, "9x6", out), tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("13 pairs used of 13"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("rectified epipolar error"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("worst pairs"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("warning"), std::string::npos) << r.out;

  const StereoCamera cam = StereoCamera::load(out);
  const Reference ref = stereoCalibReference();
  EXPECT_EQ(cam.imageSize(), cv::Size(640, 480));
  expectNear3Percent(cam.intrinsics(kLeft).K(0, 0), ref.M1(0, 0), "left fx");
  expectNear3Percent(cam.intrinsics(kLeft).K(1, 1), ref.M1(1, 1), "left fy");
  expectNear3Percent(cam.intrinsics(kRight).K(0, 0), ref.M2(0, 0), "right fx");
  expectNear3Percent(cam.intrinsics(kRight).K(1, 1), ref.M2(1, 1), "right fy");
  // stereo_calib's T is in squares; ours in mm at 25 mm a square.
  expectNear3Percent(cam.baselineMm(), 25.0 * cv::norm(ref.T), "baseline");
  // The right camera sits to the right of the left one: x_right = x_left - baseline.
  EXPECT_LT(cam.T()[0], 0);

  // The file is one `track` takes.
  const std::string seq = tmp.path("seq");
  renderSequence(seq, 2, 1);
  std::ofstream(tmp.path("quick.yml")) << "%YAML:1.0\n---\nfilter:\n  particles: 60\ninit:\n  iterations: 2\n";
  const CliRun t = runCli("track --sequence '" + seq + "' --calib '" + out + "' --config '" + tmp.path("quick.yml") +
                              "' --out '" + tmp.path("e.jsonl") + "' --no-progress",
                          tmp);
  EXPECT_EQ(t.exitCode, 0) << t.err;
  EXPECT_EQ(readJsonLines(tmp.path("e.jsonl")).size(), 2u);
}

TEST(Calibrate, BadInputIsNamedWithANonZeroExit) {
  TempDir tmp("handtrack_calibrate_bad");
  copyPairs(tmp, 1, 5);
  // A truncated image and one that is not an image: each named, its pair skipped; then
  // three pairs are too few, and the message gives the count.
  const std::string jpg = readFile(tmp.path("left03.jpg"));
  std::ofstream(tmp.path("left03.jpg"), std::ios::binary) << jpg.substr(0, jpg.size() / 2);
  std::ofstream(tmp.path("right04.jpg")) << "not an image\n";
  CliRun r = runCli(calibrateArgs(tmp.path(), "9x6", tmp.path("c.yml")), tmp);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("left03.jpg is truncated"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("right04.jpg is not a PNG, JPEG or BMP"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("only 3 of 5 pairs usable"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(tmp.path("c.yml")) && fs::file_size(tmp.path("c.yml")) > 0);

  // A board size that matches nothing in any image.
  r = runCli(calibrateArgs(kImages, "7x5", tmp.path("c.yml")), tmp);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("no pair shows a 7x5 board in both views"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("left01.jpg + right01.jpg: no 7x5 board"), std::string::npos) << r.err;

  // An image of another size is named.
  TempDir sized("handtrack_calibrate_size");
  copyPairs(sized, 1, 6);
  cv::Mat small = cv::imread(sized.path("right02.jpg"));
  cv::resize(small, small, {320, 240});
  cv::imwrite(sized.path("right02.jpg"), small);
  r = runCli(calibrateArgs(sized.path(), "9x6", sized.path("c.yml")), sized);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("right02.jpg: 320x240, the other images 640x480"), std::string::npos) << r.err;

  // Counts that differ, a malformed board, an unwritable output.
  fs::remove(sized.path("left06.jpg"));
  r = runCli(calibrateArgs(sized.path(), "9x6", sized.path("c.yml")), sized);
  EXPECT_NE(r.err.find("--left names 5 images and --right 6"), std::string::npos) << r.err;
  r = runCli(calibrateArgs(kImages, "9by6", tmp.path("c.yml")), tmp);
  EXPECT_NE(r.err.find("--board 9by6: expected COLSxROWS"), std::string::npos) << r.err;
  r = runCli(calibrateArgs(kImages, "9x6", "/nonexistent/dir/c.yml"), tmp);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("/nonexistent/dir/c.yml: cannot open for writing"), std::string::npos) << r.err;
}

TEST(Calibrate, CamerasGivenTheWrongWayRoundAreSaid) {
  TempDir tmp("handtrack_calibrate_swapped");
  copyPairs(tmp, 1, 9);
  const CliRun r = runCli("calibrate --left '" + tmp.path() + "/right*.jpg' --right '" + tmp.path() +
                              "/left*.jpg' --board 9x6 --square-size 25 --out '" + tmp.path("c.yml") + "'",
                          tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.out.find("the camera given as right sits to the left"), std::string::npos) << r.out;
  EXPECT_GT(StereoCamera::load(tmp.path("c.yml")).T()[0], 0);
}

TEST(Calibrate, BoardSizes) {
  EXPECT_EQ(parseBoardSize("9x6"), cv::Size(9, 6));
  EXPECT_EQ(parseBoardSize(" 7X5 "), cv::Size(7, 5));
  EXPECT_THROW(parseBoardSize("9"), Error);
  EXPECT_THROW(parseBoardSize("2x5"), Error);
  EXPECT_THROW(parseBoardSize("6x6"), Error);
  EXPECT_THROW(parseBoardSize("-9x6"), Error);
}

namespace {
std::vector<cv::Point2f> boardAt(float x, float y) {
  std::vector<cv::Point2f> p;
  for (int r = 0; r < 6; ++r)
    for (int c = 0; c < 9; ++c) p.emplace_back(x + 20.f * c, y + 20.f * r);
  return p;
}
}  // namespace

TEST(Calibrate, StillBoardPickerTakesAPairOncePerHeldPose) {
  StillBoardPicker picker;  // still: under 1.5 px for 5 frames; new pose: 40 px away
  const std::vector<cv::Point2f> none;
  int taken = 0;
  // Moving 5 px a frame: never still.
  for (int i = 0; i < 10; ++i) taken += picker.offer(boardAt(100.f + 5 * i, 100), boardAt(80.f + 5 * i, 100));
  EXPECT_EQ(taken, 0);
  // Held (with half a pixel of jitter): taken on the fifth still frame, once.
  std::vector<bool> takes;
  for (int i = 0; i < 12; ++i) takes.push_back(picker.offer(boardAt(150.f + 0.5f * (i % 2), 100), boardAt(130, 100)));
  EXPECT_EQ(std::count(takes.begin(), takes.end(), true), 1);
  EXPECT_TRUE(takes[4]) << "the fifth frame of the pose (the first still one after moving counts from there)";
  // Lost in one view: nothing.
  for (int i = 0; i < 8; ++i) EXPECT_FALSE(picker.offer(boardAt(300, 200), none));
  // Moved 20 px and held: too close to the last pair.
  for (int i = 0; i < 8; ++i) EXPECT_FALSE(picker.offer(boardAt(170, 100), boardAt(150, 100)));
  // Moved 100 px and held: taken.
  taken = 0;
  for (int i = 0; i < 8; ++i) taken += picker.offer(boardAt(250, 100), boardAt(230, 100));
  EXPECT_EQ(taken, 1);
  EXPECT_TRUE(std::isinf(meanCornerMotion(boardAt(0, 0), none)));
}

TEST(Calibrate, PairsPickedFromARecordedSequenceWhereTheBoardHeldStill) {
  TempDir tmp("handtrack_calibrate_video");
  // The sample pairs as a video: each held for 6 frames, as a user holds a board.
  const std::string seq = tmp.path("seq");
  SequenceWriter w(seq, nullptr);
  int pairs = 0;
  for (int i = 1; i <= 14; ++i) {
    char n[8];
    std::snprintf(n, sizeof(n), "%02d", i);
    if (!fs::exists(kImages + "/left" + n + ".jpg")) continue;  // the samples have no pair 10
    const cv::Mat l = cv::imread(kImages + "/left" + n + ".jpg"), r = cv::imread(kImages + "/right" + n + ".jpg");
    ++pairs;
    for (int k = 0; k < 6; ++k) w.write(l, r, w.written(), 33.0 * w.written());
  }
  ASSERT_EQ(pairs, 13);
  const CliRun r = runCli("calibrate --sequence '" + seq + "' --board 9x6 --square-size 25 --pairs 20 --save-pairs '" +
                              tmp.path("taken") + "' --out '" + tmp.path("c.yml") + "'",
                          tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const StereoCamera cam = StereoCamera::load(tmp.path("c.yml"));
  const Reference ref = stereoCalibReference();
  expectNear3Percent(cam.intrinsics(kLeft).K(0, 0), ref.M1(0, 0), "left fx");
  expectNear3Percent(cam.baselineMm(), 25.0 * cv::norm(ref.T), "baseline");
  // Poses closer than 40 px to the pair before are not taken again; most are distinct.
  int saved = 0;
  for (const auto& e : fs::directory_iterator(tmp.path("taken"))) saved += e.path().filename().string().rfind("left", 0) == 0;
  EXPECT_GE(saved, 9);
  EXPECT_LE(saved, 13);
  EXPECT_NE(r.err.find("pair " + std::to_string(saved) + " of 20 taken"), std::string::npos) << r.err;
}

TEST(Record, ARecordedSequenceTracksAsItsSource) {
  TempDir tmp("handtrack_record");
  const std::string src = tmp.path("src"), rec = tmp.path("rec");
  renderSequence(src, 6, 5);
  CliRun r = runCli("record --sequence '" + src + "' --out '" + rec + "'", tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("6 stereo frames written"), std::string::npos) << r.err;
  EXPECT_EQ(countSequenceFrames(rec), 6);
  // Timestamps: a header and one line a frame, times not decreasing.
  std::ifstream times(rec + "/timestamps.csv");
  std::string line;
  std::getline(times, line);
  EXPECT_EQ(line, "frame,source_frame,time_ms");
  int lines = 0;
  double last = -1;
  while (std::getline(times, line)) {
    int f = -1, s = -1;
    double ms = -1;
    ASSERT_EQ(std::sscanf(line.c_str(), "%d,%d,%lf", &f, &s, &ms), 3) << line;
    EXPECT_EQ(f, lines);
    EXPECT_EQ(s, lines);
    EXPECT_GE(ms, last);
    last = ms;
    ++lines;
  }
  EXPECT_EQ(lines, 6);

  std::ofstream(tmp.path("quick.yml")) << "%YAML:1.0\n---\nfilter:\n  particles: 80\ninit:\n  iterations: 3\n";
  auto track = [&](const std::string& seq, const std::string& out) {
    const CliRun t = runCli("track --sequence '" + seq + "' --config '" + tmp.path("quick.yml") + "' --backend cpu --out '" +
                                out + "' --no-progress",
                            tmp);
    EXPECT_EQ(t.exitCode, 0) << t.err;
    return readJsonLines(out);
  };
  const auto a = track(src, tmp.path("a.jsonl")), b = track(rec, tmp.path("b.jsonl"));
  ASSERT_EQ(a.size(), 6u);
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].valid, b[i].valid) << i;
    for (int k = 0; k < kStateDim; ++k) EXPECT_EQ(a[i].state[k], b[i].state[k]) << "frame " << i << " dof " << k;
  }

  // The folder now holds a sequence: refused, nothing overwritten.
  r = runCli("record --sequence '" + src + "' --out '" + rec + "'", tmp);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("already holds a sequence"), std::string::npos) << r.err;
}

TEST(Record, AFailedFrameIsCountedAndNotWritten) {
  TempDir tmp("handtrack_record_bad");
  const std::string src = tmp.path("src"), rec = tmp.path("rec");
  renderSequence(src, 5, 1);
  std::ofstream(framePath(src, kRight, 2), std::ios::trunc) << "truncated";
  const CliRun r = runCli("record --sequence '" + src + "' --out '" + rec + "' --frames 3", tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("frame 2 of " + src + " dropped"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("3 stereo frames written"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 dropped: frame 2"), std::string::npos) << r.err;
  EXPECT_EQ(countSequenceFrames(rec), 3);
  // The frames kept are the source's 0, 1 and 3, pixel for pixel; the lost one is in the
  // timestamps as the gap in source_frame.
  const cv::Mat kept = cv::imread(framePath(rec, kLeft, 2)), source3 = cv::imread(framePath(src, kLeft, 3));
  EXPECT_EQ(cv::norm(kept, source3, cv::NORM_INF), 0.0);
  EXPECT_NE(readFile(rec + "/timestamps.csv").find("\n2,3,"), std::string::npos);
  EXPECT_TRUE(fs::exists(rec + "/calib.yml"));
}

TEST(Record, SequenceWriterRefusesAnEmptyImage) {
  TempDir tmp("handtrack_writer");
  SequenceWriter w(tmp.path("s"), nullptr);
  const cv::Mat img(4, 6, CV_8UC3, cv::Scalar(1, 2, 3));
  w.write(img, img, 0, 0.0);
  EXPECT_THROW(w.write(img, cv::Mat(), 1, 1.0), Error);
  EXPECT_EQ(w.written(), 1);
  EXPECT_EQ(countSequenceFrames(tmp.path("s")), 1);
  EXPECT_FALSE(fs::exists(tmp.path("s/calib.yml")));
}

TEST(Calibrate, ImageSizeIsReadFromTheHeaderBeforeDecoding) {
  const cv::Mat img(37, 53, CV_8UC3, cv::Scalar(10, 20, 30));
  for (const char* ext : {".png", ".jpg", ".bmp"}) {
    std::vector<unsigned char> bytes;
    ASSERT_TRUE(cv::imencode(ext, img, bytes)) << ext;
    const auto s = statedImageSize(bytes);
    ASSERT_TRUE(s.has_value()) << ext;
    EXPECT_EQ(*s, cv::Size(53, 37)) << ext;
    std::string why;
    EXPECT_EQ(decodeBoardImage(bytes, why).size(), cv::Size(53, 37)) << ext << ": " << why;
    // Cut inside the header: no size, nothing decoded.
    const std::vector<unsigned char> cut(bytes.begin(), bytes.begin() + 12);
    EXPECT_FALSE(statedImageSize(cut).has_value()) << ext;
    EXPECT_TRUE(decodeBoardImage(cut, why).empty()) << ext;
  }
  // A BMP header stating 30000 x 30000 pixels (found by fuzzing: OpenCV allocated 2.4 GB
  // for it): refused from the header.
  std::vector<unsigned char> bmp;
  ASSERT_TRUE(cv::imencode(".bmp", img, bmp));
  for (int k = 0; k < 2; ++k)
    for (int byte = 0; byte < 4; ++byte) bmp[18 + 4 * k + byte] = static_cast<unsigned char>((30000 >> (8 * byte)) & 0xff);
  EXPECT_EQ(*statedImageSize(bmp), cv::Size(30000, 30000));
  std::string why;
  EXPECT_TRUE(decodeBoardImage(bmp, why).empty());
  EXPECT_NE(why.find("states an image of 30000x30000 pixels"), std::string::npos) << why;
  // OS/2's 12-byte header: 16-bit sizes.
  std::vector<unsigned char> os2 = {'B', 'M', 0, 0, 0, 0, 0, 0, 0, 0, 26, 0, 0, 0, 12, 0, 0, 0, 44, 1, 200, 0, 1, 0, 24, 0};
  EXPECT_EQ(*statedImageSize(os2), cv::Size(300, 200));
  EXPECT_FALSE(plausibleImageSize({30000, 30000}));
  EXPECT_TRUE(plausibleImageSize({1920, 1080}));
}

TEST(Record, CtrlCLeavesAWholeSequence) {
  TempDir tmp("handtrack_record_sigint");
  const std::string src = tmp.path("src"), rec = tmp.path("rec");
  renderSequence(src, 60, 2);
  // SIGINT once the third frame is written (its handler is installed by then; a shell's
  // background job would ignore one sent sooner), or just after the end on a fast machine:
  // exit 0, and the folder holds whole pairs, one timestamp line each.
  const std::string cmd = "'" + std::string(HANDTRACK_BINARY) + "' record --sequence '" + src + "' --out '" + rec +
                          "' 2>'" + tmp.path("err.txt") + "' & p=$!; i=0; while [ ! -e '" + framePath(rec, kLeft, 2) +
                          "' ] && [ $i -lt 200 ]; do sleep 0.02; i=$((i+1)); done; kill -INT $p; wait $p";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << readFile(tmp.path("err.txt"));
  const int frames = countSequenceFrames(rec);
  EXPECT_GT(frames, 0);
  int right = 0;
  while (fs::exists(framePath(rec, kRight, right))) ++right;
  EXPECT_EQ(right, frames);
  std::ifstream times(rec + "/timestamps.csv");
  int lines = -1;  // the header
  for (std::string line; std::getline(times, line);) ++lines;
  EXPECT_EQ(lines, frames);
  const std::string err = readFile(tmp.path("err.txt"));
  EXPECT_NE(err.find(std::to_string(frames) + " stereo frames written"), std::string::npos) << err;
  for (const auto& e : fs::directory_iterator(rec + "/left")) EXPECT_EQ(e.path().extension(), ".png") << e.path();
  if (frames < 60) {
    EXPECT_NE(err.find("stopped by SIGINT"), std::string::npos) << err;
  }
}

TEST(Record, TrackRecordsWhatItReadsAndThatTracksTheSame) {
  TempDir tmp("handtrack_track_record");
  const std::string src = tmp.path("src"), rec = tmp.path("rec");
  renderSequence(src, 8, 3);
  std::ofstream(tmp.path("quick.yml")) << "%YAML:1.0\n---\nfilter:\n  particles: 80\ninit:\n  iterations: 3\n";
  const std::string base = "track --config '" + tmp.path("quick.yml") + "' --backend cpu --no-progress ";
  CliRun r = runCli(base + "--sequence '" + src + "' --record '" + rec + "' --out '" + tmp.path("a.jsonl") + "'", tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_NE(r.err.find("8 frames recorded to " + rec), std::string::npos) << r.err;
  EXPECT_EQ(countSequenceFrames(rec), 8);
  EXPECT_TRUE(fs::exists(rec + "/calib.yml"));
  r = runCli(base + "--sequence '" + rec + "' --out '" + tmp.path("b.jsonl") + "'", tmp);
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto a = readJsonLines(tmp.path("a.jsonl")), b = readJsonLines(tmp.path("b.jsonl"));
  ASSERT_EQ(a.size(), 8u);
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i)
    for (int k = 0; k < kStateDim; ++k) EXPECT_EQ(a[i].state[k], b[i].state[k]) << "frame " << i << " dof " << k;
  // A folder that holds a sequence already is refused before the first frame.
  r = runCli(base + "--sequence '" + src + "' --record '" + rec + "' --out '" + tmp.path("c.jsonl") + "'", tmp);
  EXPECT_EQ(r.exitCode, 1);
  EXPECT_NE(r.err.find("already holds a sequence"), std::string::npos) << r.err;
  EXPECT_TRUE(!fs::exists(tmp.path("c.jsonl")) || fs::file_size(tmp.path("c.jsonl")) == 0);
}
