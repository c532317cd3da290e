// The tracking `handtrack track` does, one stereo frame at a time: two BGR frames in, the
// frame's record out (what one line of its JSON Lines output holds). runTracking feeds it
// from a StereoSource; the Python module feeds it the frames its caller holds.
#pragma once
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "handtrack/model/hand_model.hpp"
// After hand_model.hpp: HandSide's kLeft and kRight would shadow the camera's otherwise.
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/camera/stereo_source.hpp"
#include "handtrack/common/stage_timings.hpp"
#include "handtrack/cues/cue_images.hpp"
#include "handtrack/cues/palm_detector.hpp"
#include "handtrack/cues/stereo_matching.hpp"
#include "handtrack/filter/tracker.hpp"
#include "handtrack/filter/tracker_config.hpp"
#include "handtrack/output/one_euro_filter.hpp"
#include "handtrack/output/robot_hand.hpp"
#include "handtrack/rating/opencl_backend.hpp"

namespace handtrack {

struct LiveTrackerOptions {
  std::string backend = "auto";  // cpu | reference | opencl | auto
  OpenClOptions opencl;          // device and kernel options of the opencl backend
  // The palm detector's network (palm_detector.hpp); "" takes the one shipped
  // (defaultPalmModelPath), "none" finds the hand on the skin blobs alone.
  std::string palmModel;
  std::string skinSample;  // "X,Y,W,H" in the first left frame, or empty
  std::string robotFile;   // robot hand YAML; empty: the embedded Gifu Hand III
  double fps = 30.0;       // frame rate, for the robot joints' smoothing
  double mpiTimeoutS = 10; // under mpirun: the wait for a rank's ratings
};

// "auto" prefers OpenCL and says on stderr which device it uses; when OpenCL cannot be
// used it says why and that it rates on the CPU instead (never silently).
std::unique_ptr<RatingBackend> makeBackend(const std::string& name, const HandModel& model,
                                           const RatingParams& params, const OpenClOptions& opencl);

// Throws handtrack::Error naming frame `index` unless both images are 8-bit BGR of the
// calibration's size.
void checkStereoFrame(const cv::Mat& left, const cv::Mat& right, int index, const StereoCamera& camera);

struct TrackedFrame {
  FrameRecord record;            // as written to the JSON Lines output (toJson)
  TrackResult result;            // the tracker's own: estimate, valid, reason, quality
  std::vector<double> robotDeg;  // the robot hand's joints; empty before the first valid frame
};

class LiveTracker {
 public:
  // Throws handtrack::Error for a backend or palm model that cannot be used, or an
  // unreadable robot file. A named backend is made here; "auto" at the first frame (its
  // device then starts while the first frames are rated on the CPU: WarmStartBackend).
  LiveTracker(const StereoCamera& camera, const HandModel& handFile, TrackerConfig config,
              const LiveTrackerOptions& options);
  ~LiveTracker();
  LiveTracker(const LiveTracker&) = delete;
  LiveTracker& operator=(const LiveTracker&) = delete;

  // One stereo frame, 8-bit BGR at the calibration's size (handtrack::Error naming the
  // frame otherwise). index: its number in the output; timeMs: its time.
  TrackedFrame track(const cv::Mat& left, const cv::Mat& right, int index, double timeMs);
  // The frame the next track() will be given, where the caller already holds it (a file's):
  // while the next track() rates its own frame, that frame's model-free cue images (and its
  // palms, where a palm check is likely due) are made on a thread of their own. The output
  // is the same as without; only the time changes. The images must stay unchanged until then.
  void setNextFrame(const cv::Mat& left, const cv::Mat& right, int index);

  // The model drawn over both views where a hand is tracked (or this frame was valid).
  void drawOverlay(cv::Mat& left, cv::Mat& right) const;
  const RobotHand& robot() const { return robot_; }
  const HandModel& model() const { return model_; }
  // Nullptr before the first frame.
  const Tracker* tracker() const { return tracker_.get(); }
  RatingBackend* backend() const { return backend_.get(); }
  // Where the time went so far: cue images, detection and the tracker's stages.
  StageTimings timings() const;
  int frames() const { return frames_; }

 private:
  StereoCamera camera_;
  HandModel model_;
  TrackerConfig config_;
  LiveTrackerOptions options_;
  OpenClOptions opencl_;
  int maxStep_ = 0;
  std::unique_ptr<RatingBackend> backend_;
  std::unique_ptr<PalmDetector> palmDetector_;
  RobotHand gifu_, robot_;
  bool otherRobot_ = false;
  std::unique_ptr<OneEuroVectorFilter> smoother_;
  std::unique_ptr<Tracker> tracker_;
  std::unique_ptr<CueExtractor> cues_[2];
  ViewCues views_[2];
  std::unique_ptr<StereoMatcher> matcher_;
  bool matching_ = true;  // off for a rig the matcher cannot rectify
  HandState last_ = HandState::Zero();
  double lastSize_ = 1.0;  // the fitted hand size at the last valid estimate
  bool lastValid_ = false;
  std::vector<double> robotDeg_, gifuDeg_;  // empty until the first valid estimate
  int validRun_ = 0;  // valid frames in a row: the skin model learns from a settled track only
  int budgetStep_ = 0;  // the pixel budget's last step (0: none yet)
  int frames_ = 0;
  StageTimings times_;  // the stages outside the tracker's
  // The next frame (setNextFrame), and what a thread made of it while this one rated: its
  // cue images at `preparedSize`, its raw palms if it looked. Declared last: the thread is
  // waited for before anything it uses goes.
  struct Prepared {
    int index = -1;           // the frame it is for (-1: none)
    const uchar* data[2] = {nullptr, nullptr};  // and its images (the same frame, not its number alone)
    cv::Size size;            // the processing size its cue images were made at
    bool cues = false;        // both views' cue images were made
    std::optional<StereoPalms> palms;  // each view's palms in its raw frame, if it looked
    double ms = 0;            // the thread's time
  };
  StereoFrame next_;  // empty: none given since the last was prepared
  Prepared prepared_;
  std::future<void> preparing_;
  // Starts preparing next_ at this frame's processing size; lookForPalms: the palm detector
  // too.
  void prepareNext(cv::Size processing, bool lookForPalms);
  // Waits for the thread, if one runs.
  void waitForPrepared();
};

}  // namespace handtrack
