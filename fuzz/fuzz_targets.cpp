#include "fuzz_targets.hpp"

#include <algorithm>
#include <exception>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <unistd.h>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/output/output_sinks.hpp"
#include "handtrack/output/robot_hand.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/camera/stereo_calibration.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/camera/stereo_source.hpp"
#include "handtrack/filter/tracker_config.hpp"

namespace handtrack::fuzz {
namespace {

// A folder of this process's own: fuzzers may run several processes side by side.
std::filesystem::path scratch() {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("handtrack-fuzz-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

std::string write(const std::filesystem::path& path, const std::string& bytes) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return path.string();
}

// Two files from one input: cut at the first "\n---8<---\n", or in the middle without one.
std::pair<std::string, std::string> splitTwo(const std::string& all) {
  const std::string cut = "\n---8<---\n";
  const size_t at = all.find(cut);
  if (at == std::string::npos) return {all.substr(0, all.size() / 2), all.substr(all.size() / 2)};
  return {all.substr(0, at), all.substr(at + cut.size())};
}

void calibration(const std::string& in) { StereoCamera::load(write(scratch() / "calib.yml", in)); }

void stereoCalibPair(const std::string& in) {
  const auto [intrinsics, extrinsics] = splitTwo(in);
  StereoCamera::loadStereoCalibPair(write(scratch() / "intrinsics.yml", intrinsics),
                                    write(scratch() / "extrinsics.yml", extrinsics), 25.0,
                                    cv::Size(640, 480));
}

void handModel(const std::string& in) {
  (void)HandModel::fromYaml(in, "<fuzz hand>").keypoints(HandState::Zero());
}

void trackerConfig(const std::string& in) {
  static const TrackerConfig defaults = defaultTrackerConfig();
  parseTrackerConfig(in, "<fuzz config>", defaults);
}

void robotHand(const std::string& in) {
  (void)RobotHand::fromYaml(in, "<fuzz robot>").anglesDeg(HandState::Zero());
}

void jsonLines(const std::string& in) { readJsonLines(write(scratch() / "estimate.jsonl", in)); }

void udpTarget(const std::string& in) { parseUdpTarget(in); }

// The input as both views' first frame of a sequence folder, read as `track --sequence`
// reads it, then turned into cue images under a calibration of the size it decoded to.
void sequenceFrame(const std::string& in) {
  const std::filesystem::path dir = scratch() / "seq";
  write(dir / "left" / "000000.png", in);
  write(dir / "right" / "000000.png", in);
  StereoFrame frame;
  if (openSequenceDir(dir.string())->read(frame) != ReadStatus::kFrame) return;
  const cv::Size s = frame.left.size();
  if (s.width < 2 || s.height < 2 || s.area() > 4096 * 4096) return;
  CameraIntrinsics k;
  k.K = cv::Matx33d(100, 0, s.width / 2.0, 0, 100, s.height / 2.0, 0, 0, 1);
  k.distortion = cv::Mat::zeros(1, 5, CV_64F);
  const StereoCamera camera = StereoCamera::fromParts(s, k, k, cv::Matx33d::eye(), cv::Vec3d(-90, 0, 0));
  CueParams p;
  p.processing = cv::Size(s.width / 2, s.height / 2);
  CueExtractor cues(camera, kLeft, p);
  ViewCues out;
  cues.extract(frame.left, out);
}

// The input as an image of `handtrack calibrate`: decoded, then searched for a 9x6 board
// when it is of a camera's size (the search on a huge image would only be slow).
void calibrationImage(const std::string& in) {
  std::string why;
  const cv::Mat m = decodeBoardImage(std::vector<unsigned char>(in.begin(), in.end()), why);
  if (m.empty() || m.total() > 640 * 480) return;
  (void)findBoard(m, cv::Size(9, 6), true);
}

}  // namespace

const std::vector<Target>& targets() {
  static const std::vector<Target> all = {
      {"calibration", calibration},   {"stereo_calib_pair", stereoCalibPair},
      {"hand_model", handModel},      {"tracker_config", trackerConfig},
      {"robot_hand", robotHand},      {"json_lines", jsonLines},
      {"sequence_frame", sequenceFrame}, {"udp_target", udpTarget},
      {"calibration_image", calibrationImage},
  };
  return all;
}

const Target& target(const std::string& name) {
  for (const Target& t : targets())
    if (t.name == name) return t;
  throw std::out_of_range("no fuzz target '" + name + "'");
}

std::string check(const Target& t, const uint8_t* data, size_t size) {
  try {
    t.parse(std::string(reinterpret_cast<const char*>(data), size));
  } catch (const Error&) {
    // the contract: a plain message naming the input
  } catch (const std::exception& e) {
    return t.name + ": an exception other than handtrack::Error escaped: " + e.what();
  }
  return {};
}

}  // namespace handtrack::fuzz
