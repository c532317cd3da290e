// Reading and writing what DESIGN.md fixes on disk: stereo sequence folders and the JSON
// Lines of ground truth and tracking output (same keys, so one evaluator reads both).
#pragma once
#include <condition_variable>
#include <deque>
#include <exception>
#include <fstream>
#include <mutex>
#include <thread>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handtrack/model/hand_state.hpp"
#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

// One line of truth.jsonl or of a tracker's output.
struct FrameRecord {
  int frame = 0;
  double timeMs = 0;
  HandState state = HandState::Zero();
  int stateDim = kStateDim;  // keys of `state` written / read: 17, or 14 with the thumb fixed
  bool hasState = true;  // false: keypoints only (e.g. real ground truth, no model state)
  Keypoints keypoints = zeroKeypoints();
  bool valid = true;  // false: the tracker had lost the hand in this frame
  // Truth of the `transitions` motion only: "hold" or "change", and the posture pair
  // (1-based, as in the paper's Table I); empty / 0 elsewhere.
  std::string phase;
  int fromPosture = 0;
  int toPosture = 0;
  nlohmann::json extra = nlohmann::json::object();  // other keys, carried through unchanged
};

nlohmann::json toJson(const FrameRecord& r);
// `where` names the file and line for error messages ("truth.jsonl:12").
FrameRecord frameRecordFromJson(const nlohmann::json& j, const std::string& where);
// The first `dims` DOF by name (17, or the paper's 14 with the thumb fixed).
nlohmann::json stateToJson(const HandState& s, int dims = kStateDim);
// Reads 14 or 17 DOF (the thumb's left at 0 when absent); `dims` receives which.
HandState stateFromJson(const nlohmann::json& j, const std::string& where, int* dims = nullptr);

// Reads every line; throws handtrack::Error naming file:line and the key on bad input.
std::vector<FrameRecord> readJsonLines(const std::string& path);

// Appends one JSON object per line and flushes it, so a crash or a kill leaves a valid file
// holding every frame written so far.
// Each line reaches the file in one write(2), newline included: a reader, or a program
// killed at any moment, sees only whole lines.
class JsonLinesWriter {
 public:
  explicit JsonLinesWriter(const std::string& path);
  ~JsonLinesWriter();
  JsonLinesWriter(const JsonLinesWriter&) = delete;
  JsonLinesWriter& operator=(const JsonLinesWriter&) = delete;
  void write(const nlohmann::json& j);
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
};

// Writes stereo frames as a sequence folder (what `handtrack record` makes): DIR/left/ and
// DIR/right/ PNGs numbered from 000000 without gaps, DIR/calib.yml when a camera is given,
// and DIR/timestamps.csv (`frame,source_frame,time_ms`, one line a frame, flushed) so the
// time between frames, and frames the source lost, can be read afterwards. A pair's two
// images are written under temporary names and renamed, the left one last, so a run killed
// at any moment leaves whole pairs only.
class SequenceWriter {
 public:
  // Refuses (handtrack::Error naming it) a folder that already holds frames, or one that
  // cannot be written.
  SequenceWriter(const std::string& dir, const StereoCamera* camera);
  void write(const cv::Mat& left, const cv::Mat& right, int sourceFrame, double timeMs);
  int written() const { return written_; }
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  std::ofstream times_;
  int written_ = 0;
};

// A SequenceWriter on a thread of its own (`track --record`), so that encoding the PNGs
// does not hold up tracking: frames queue, at most `maxQueued` (then push() waits: a
// recording loses no frame), and finish() writes the rest. A write error is raised by the
// next push() or by finish().
class SequenceRecorder {
 public:
  SequenceRecorder(const std::string& dir, const StereoCamera* camera, size_t maxQueued = 30);
  ~SequenceRecorder();  // finishes; errors then are dropped (finish() reports them)
  SequenceRecorder(const SequenceRecorder&) = delete;
  SequenceRecorder& operator=(const SequenceRecorder&) = delete;
  // Queues copies of the two images.
  void push(const cv::Mat& left, const cv::Mat& right, int sourceFrame, double timeMs);
  // Waits until every queued frame is written; returns how many were written in all.
  int finish();
  const std::string& dir() const { return writer_.dir(); }

 private:
  struct Item {
    cv::Mat left, right;
    int sourceFrame;
    double timeMs;
  };
  void run();
  void rethrow();

  SequenceWriter writer_;
  size_t maxQueued_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Item> queue_;
  bool closing_ = false;
  std::exception_ptr error_;
  std::thread thread_;
};

// DIR/left/000123.png and DIR/right/000123.png.
std::string framePath(const std::string& dir, int view, int frame);
// Number of consecutive frames 000000, 000001, ... present in DIR/left.
int countSequenceFrames(const std::string& dir);

}  // namespace handtrack
