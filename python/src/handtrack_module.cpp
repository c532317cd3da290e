// The Python module `handtrack._handtrack`: the tracker of `handtrack track`, fed frame by
// frame with NumPy arrays (LiveTracker), and what goes with it: the calibration, the robot
// mapping and synthetic sequences. The package's __init__.py re-exports it.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "handtrack/cli/live_tracker.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack_embedded.hpp"

namespace py = pybind11;
using namespace handtrack;

namespace {

// A frame as OpenCV gives it in Python: uint8, rows x cols x 3 (BGR), C-contiguous. Wrapped
// without a copy.
cv::Mat asBgr(const py::array& a, const char* which) {
  if (!py::isinstance<py::array_t<uint8_t>>(a) || a.dtype().kind() != 'u' || a.itemsize() != 1)
    throw Error(std::string(which) + " frame: expected a uint8 array (BGR, as cv2 gives it), got dtype " +
                py::str(a.dtype()).cast<std::string>());
  if (a.ndim() != 3 || a.shape(2) != 3)
    throw Error(std::string(which) + " frame: expected shape (rows, cols, 3), got " +
                py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim()))))
                    .cast<std::string>());
  if (!(a.flags() & py::array::c_style))
    throw Error(std::string(which) + " frame: the array must be C-contiguous (numpy.ascontiguousarray)");
  return cv::Mat(static_cast<int>(a.shape(0)), static_cast<int>(a.shape(1)), CV_8UC3,
                 const_cast<void*>(a.data()));
}

struct Result {
  int frame = 0;
  double timeMs = 0;
  bool valid = false;
  std::string reason;
  bool initialised = false;
  HandState state = HandState::Zero();
  int stateDim = kStateDim;
  Keypoints keypoints = zeroKeypoints();
  std::vector<std::string> robotJoints;
  std::vector<double> robotDeg;
  std::map<std::string, double> timings;
  std::string json;  // the line `handtrack track` writes for this frame

  py::array_t<double> keypointsArray() const {
    py::array_t<double> a({kNumKeypoints, 3});
    auto m = a.mutable_unchecked<2>();
    for (int k = 0; k < kNumKeypoints; ++k)
      for (int d = 0; d < 3; ++d) m(k, d) = keypoints[static_cast<size_t>(k)][d];
    return a;
  }
  std::map<std::string, double> angles() const {
    std::map<std::string, double> out;
    for (int i = 0; i < stateDim; ++i) out[std::string(stateName(i))] = state[i];
    return out;
  }
  std::map<std::string, double> robot() const {
    std::map<std::string, double> out;
    for (size_t i = 0; i < robotDeg.size(); ++i) out[robotJoints[i]] = robotDeg[i];
    return out;
  }
};

// One LiveTracker. Calls from several threads take turns (the mutex); each call releases
// the GIL while it tracks.
class PyTracker {
 public:
  PyTracker(const std::string& calib, const std::optional<std::string>& config, const std::string& hand,
            std::optional<int> particles, const std::string& backend, std::optional<int> seed,
            const std::optional<std::string>& palmModel, const std::optional<std::string>& handModel,
            const std::optional<std::string>& thumb, const std::optional<std::string>& robot, double fps)
      : fps_(fps) {
    if (hand != "right" && hand != "left") throw Error("hand: must be 'right' or 'left', got '" + hand + "'");
    if (thumb && *thumb != "tracked" && *thumb != "fixed")
      throw Error("thumb: must be 'tracked' or 'fixed', got '" + *thumb + "'");
    if (!(fps > 0)) throw Error("fps: must be positive");
    const StereoCamera camera = StereoCamera::load(calib);
    TrackerConfig c = config ? loadTrackerConfig(*config) : defaultTrackerConfig();
    if (particles) {
      if (*particles < 1) throw Error("particles: must be at least 1");
      c.filter.particles = *particles;
    }
    if (seed) {
      if (*seed < 0) throw Error("seed: must be 0 or more");
      c.filter.seed = static_cast<uint64_t>(*seed);
    }
    if (thumb) c.hand.thumb = *thumb == "tracked" ? HandParams::Thumb::kTracked : HandParams::Thumb::kFixed;
    HandModel m = handModel ? HandModel::load(*handModel) : HandModel::defaultModel();
    if (hand == "left") m = m.withSide(HandSide::kLeft);
    m = withHandParams(m, c.hand);
    // As `handtrack track`: a hand file whose size was fitted keeps it.
    if (m.geometry().sizeFitted) {
      c.size.fit = false;
      c.size.autoFitFrames = 0;
    }
    LiveTrackerOptions o;
    o.backend = backend;
    o.palmModel = palmModel.value_or(defaultPalm());
    o.robotFile = robot.value_or("");
    o.fps = fps;
    live_ = std::make_unique<LiveTracker>(camera, m, c, o);
  }

  Result track(const py::array& left, const py::array& right, std::optional<double> timeMs) {
    const cv::Mat l = asBgr(left, "left"), r = asBgr(right, "right");
    Result out;
    {
      py::gil_scoped_release unlocked;
      std::lock_guard<std::mutex> lock(mutex_);
      const StageTimings before = live_->timings();
      LapClock clock;
      const int index = live_->frames();
      const TrackedFrame f = live_->track(l, r, index, timeMs.value_or(index * 1000.0 / fps_));
      const double totalMs = clock.lap();
      const StageTimings after = live_->timings();
      const FrameRecord& rec = f.record;
      out.frame = rec.frame;
      out.timeMs = rec.timeMs;
      out.valid = rec.valid;
      out.reason = rec.valid ? "" : f.result.reason;
      out.initialised = f.result.initialised;
      out.state = rec.state;
      out.stateDim = rec.stateDim;
      out.keypoints = rec.keypoints;
      out.robotJoints = live_->robot().jointNames();
      out.robotDeg = f.robotDeg;
      // Every stage but reading: the module is handed its frames.
      const std::vector<NamedStage> a = namedStages(after), b = namedStages(before);
      for (size_t s = 0; s < a.size(); ++s)
        if (std::string(a[s].key) != "read") out.timings[a[s].key] = a[s].ms - b[s].ms;
      out.timings["total"] = totalMs;
      out.json = toJson(rec).dump();
    }
    return out;
  }

  // Under the mutex, as track(): another thread may be tracking with the GIL released.
  int frames() {
    py::gil_scoped_release unlocked;
    std::lock_guard<std::mutex> lock(mutex_);
    return live_->frames();
  }
  std::string backendName() {
    py::gil_scoped_release unlocked;
    std::lock_guard<std::mutex> lock(mutex_);
    return live_->backend() ? live_->backend()->name() : "none yet";
  }

 private:
  // The shipped palm model: beside the package (a wheel), else where the build put it.
  static std::string defaultPalm() {
    const std::filesystem::path here =
        std::filesystem::path(py::module_::import("handtrack").attr("__file__").cast<std::string>()).parent_path();
    const std::filesystem::path packaged = here / "models" / "palm_detection" / "palm_detection_full.onnx";
    std::error_code ec;
    if (std::filesystem::is_regular_file(packaged, ec)) return packaged.string();
    return "";
  }

  double fps_;
  std::mutex mutex_;
  std::unique_ptr<LiveTracker> live_;
};

}  // namespace

PYBIND11_MODULE(_handtrack, m) {
  m.doc() = "handtrack: markerless 3D hand tracking from a calibrated stereo camera";
  m.attr("__version__") = HANDTRACK_VERSION;
  // handtrack::Error (and OpenCV's) reach Python as HandtrackError, with the CLI's message.
  static py::exception<Error> error(m, "HandtrackError", PyExc_RuntimeError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      error(e.what());
    } catch (const cv::Exception& e) {
      error(e.what());
    }
  });

  py::class_<Result>(m, "Result", "One frame's estimate, as a line of `handtrack track`'s output holds it.")
      .def_readonly("frame", &Result::frame)
      .def_readonly("time_ms", &Result::timeMs)
      .def_readonly("valid", &Result::valid, "whether the estimate explains the images (False: no pose for a robot)")
      .def_readonly("reason", &Result::reason, "why the frame is not valid ('' when it is)")
      .def_readonly("initialised", &Result::initialised, "the hand was (re)found on this frame")
      .def_property_readonly("keypoints", &Result::keypointsArray,
                             "21 x 3 float, mm, left camera frame, MediaPipe's keypoint order (the last valid estimate's)")
      .def_property_readonly("angles", &Result::angles, "the state by name: mm for tx ty tz, rad for the rest")
      .def_property_readonly("robot_joints", &Result::robot, "the robot hand's joints, degrees (empty before a valid frame)")
      .def_readonly("timings", &Result::timings, "ms this frame spent per stage, and 'total'")
      .def_readonly("json", &Result::json, "the JSON line `handtrack track` writes for this frame")
      .def("__repr__", [](const Result& r) {
        return "<handtrack.Result frame " + std::to_string(r.frame) + (r.valid ? " valid" : " invalid: " + r.reason) + ">";
      });

  py::class_<PyTracker>(m, "Tracker", "The tracker of `handtrack track`, fed one stereo frame at a time.")
      .def(py::init<const std::string&, const std::optional<std::string>&, const std::string&, std::optional<int>,
                    const std::string&, std::optional<int>, const std::optional<std::string>&,
                    const std::optional<std::string>&, const std::optional<std::string>&,
                    const std::optional<std::string>&, double>(),
           py::arg("calib"), py::arg("config") = py::none(), py::arg("hand") = "right",
           py::arg("particles") = py::none(), py::arg("backend") = "auto", py::arg("seed") = py::none(),
           py::arg("palm_model") = py::none(), py::arg("hand_model") = py::none(), py::arg("thumb") = py::none(),
           py::arg("robot") = py::none(), py::arg("fps") = 30.0)
      .def("track", &PyTracker::track, py::arg("left"), py::arg("right"), py::arg("time_ms") = py::none(),
           "Tracks one stereo frame: two uint8 BGR arrays (rows, cols, 3) of the calibration's size. "
           "time_ms defaults to frame * 1000 / fps, as `handtrack track` writes for files.")
      .def_property_readonly("frames", &PyTracker::frames, "frames tracked so far")
      .def_property_readonly("backend", &PyTracker::backendName, "the rating backend in use");

  py::class_<StereoCamera>(m, "Calibration", "A calibrated stereo camera (the project's calib.yml).")
      .def_static("load", &StereoCamera::load, py::arg("path"))
      .def("save", &StereoCamera::save, py::arg("path"))
      .def_property_readonly("image_size", [](const StereoCamera& c) {
        return py::make_tuple(c.imageSize().width, c.imageSize().height);
      })
      .def_property_readonly("baseline_mm", &StereoCamera::baselineMm);

  py::class_<RobotHand>(m, "RobotHand", "A robot hand's joints mapped from the estimate (the Gifu Hand III by default).")
      .def(py::init([](const std::optional<std::string>& path) {
             return path ? RobotHand::load(*path)
                         : RobotHand::fromYaml(std::string(embedded::gifu_hand3_yml), "<embedded gifu_hand3.yml>");
           }),
           py::arg("path") = py::none())
      .def_property_readonly("name", &RobotHand::name)
      .def_property_readonly("joint_names", &RobotHand::jointNames)
      .def("map", [](const RobotHand& h, const Result& r) {
             std::map<std::string, double> out;
             const std::vector<std::string> names = h.jointNames();
             const std::vector<double> deg = h.anglesDeg(r.state);
             for (size_t i = 0; i < names.size(); ++i) out[names[i]] = deg[i];
             return out;
           },
           py::arg("result"), "The joints (degrees) for a result's state.");

  py::module_ synth = m.def_submodule("synth", "Synthetic stereo sequences with ground truth (`handtrack synth`).");
  synth.def(
      "write_sequence",
      [](const std::string& out, int frames, const std::string& motion, uint64_t seed, const std::string& background,
         double noise, const std::optional<std::string>& thumb) {
        if (background != "plain" && background != "clutter")
          throw Error("background: must be 'plain' or 'clutter', got '" + background + "'");
        SynthOptions o;
        o.outDir = out;
        o.frames = frames;
        o.motion = motion;
        o.seed = seed;
        o.render.background = background == "clutter" ? Background::kClutter : Background::kPlain;
        o.render.noiseSigma = noise;
        HandModel m = HandModel::defaultModel();
        if (thumb) m = m.withThumbTracked(*thumb == "tracked");
        py::gil_scoped_release unlocked;
        return writeSyntheticSequence(o, m, defaultSyntheticCamera());
      },
      py::arg("out"), py::arg("frames") = 300, py::arg("motion") = "transitions", py::arg("seed") = 1,
      py::arg("background") = "plain", py::arg("noise") = 0.0, py::arg("thumb") = py::none(),
      "Renders a sequence folder (left/, right/, calib.yml, truth.jsonl) as `handtrack synth` does; "
      "returns the frames written.");
}
