// `handtrack calibrate` and `handtrack record`: from two cameras to a calibrated sequence
// folder without tools from elsewhere.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <optional>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "commands.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/output/overlay.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/camera/stereo_calibration.hpp"
#include "handtrack/common/stop_signal.hpp"

namespace handtrack::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kMaxUnreadableInARow = 30;

bool hasImageExtension(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const char* x : {".png", ".jpg", ".jpeg", ".bmp"})
    if (e == x) return true;
  return false;
}

// A folder's images, or the files a pattern such as 'DIR/left*.jpg' matches; sorted.
std::vector<std::string> listImages(const std::string& spec, const char* option) {
  std::vector<std::string> files;
  if (fs::is_directory(spec)) {
    for (const auto& e : fs::directory_iterator(spec))
      if (e.is_regular_file() && hasImageExtension(e.path())) files.push_back(e.path().string());
  } else {
    std::vector<cv::String> found;
    try {
      cv::glob(spec, found, false);
    } catch (const cv::Exception&) {
    }
    files.assign(found.begin(), found.end());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw Error(std::string(option) + " " + spec + ": no images (give a folder or a pattern such as 'DIR/left*.jpg')");
  return files;
}

std::string boardText(cv::Size s) { return std::to_string(s.width) + "x" + std::to_string(s.height); }

// Where the board was not found: "the left view", "the right view", "either view".
std::string missingViews(bool left, bool right) {
  return !left && !right ? "either view" : !left ? "the left view" : "the right view";
}

void checkSize(cv::Size& size, const cv::Mat& image, const std::string& name) {
  if (size.empty()) size = image.size();
  if (image.size() != size)
    throw Error(name + ": " + std::to_string(image.cols) + "x" + std::to_string(image.rows) + ", the other images " +
                std::to_string(size.width) + "x" + std::to_string(size.height) +
                " (all views must come from cameras at one resolution)");
}

// The still pairs `--left` and `--right` name, in sorted order.
std::vector<BoardPair> pairsFromFiles(const std::string& leftSpec, const std::string& rightSpec, cv::Size board,
                                      cv::Size& imageSize, size_t& offered) {
  const std::vector<std::string> l = listImages(leftSpec, "--left"), r = listImages(rightSpec, "--right");
  offered = l.size();
  if (l.size() != r.size())
    throw Error("--left names " + std::to_string(l.size()) + " images and --right " + std::to_string(r.size()) +
                ": pairs are taken in sorted order, so the counts must agree");
  std::vector<BoardPair> pairs;
  for (size_t i = 0; i < l.size(); ++i) {
    const std::string name = fs::path(l[i]).filename().string() + " + " + fs::path(r[i]).filename().string();
    std::string whyL, whyR;
    const cv::Mat a = readBoardImage(l[i], whyL), b = readBoardImage(r[i], whyR);
    if (a.empty() || b.empty()) {
      std::fprintf(stderr, "handtrack calibrate: warning: %s %s; pair %s skipped\n",
                   (a.empty() ? l[i] : r[i]).c_str(), (a.empty() ? whyL : whyR).c_str(), name.c_str());
      continue;
    }
    checkSize(imageSize, a, l[i]);
    checkSize(imageSize, b, r[i]);
    BoardPair p{name, findBoard(a, board), findBoard(b, board)};
    if (p.left.empty() || p.right.empty()) {
      std::fprintf(stderr, "handtrack calibrate: pair %s: no %s board in %s; dropped\n", name.c_str(),
                   boardText(board).c_str(), missingViews(!p.left.empty(), !p.right.empty()).c_str());
      continue;
    }
    pairs.push_back(std::move(p));
  }
  return pairs;
}

// Both views side by side, the corners drawn where found, and what to do next.
cv::Mat calibrationView(const StereoFrame& f, cv::Size board, const std::vector<cv::Point2f>& l,
                        const std::vector<cv::Point2f>& r, int taken, int wanted) {
  cv::Mat a = f.left.clone(), b = f.right.clone(), both;
  cv::drawChessboardCorners(a, board, l, !l.empty());
  cv::drawChessboardCorners(b, board, r, !r.empty());
  cv::hconcat(a, b, both);
  const std::string text = "pairs " + std::to_string(taken) + "/" + std::to_string(wanted) +
                           ": hold the board still in both views (space: take now, Esc: stop)";
  cv::putText(both, text, {10, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 255, 255}, 2);
  return both;
}

struct LiveOptions {
  int wanted = 15;
  std::string saveDir;  // the pairs taken, as leftNN.png / rightNN.png
};

// Keeps a pair taken from video (and its two images, with --save-pairs).
void takePair(const StereoFrame& f, const std::vector<cv::Point2f>& l, const std::vector<cv::Point2f>& r,
              const LiveOptions& o, std::vector<BoardPair>& pairs) {
  char name[32];
  std::snprintf(name, sizeof(name), "%02d", static_cast<int>(pairs.size()) + 1);
  pairs.push_back({"frame " + std::to_string(f.index) + " (pair " + name + ")", l, r});
  if (!o.saveDir.empty()) {
    for (const auto& [view, image] : {std::pair{"left", &f.left}, std::pair{"right", &f.right}}) {
      const std::string path = (fs::path(o.saveDir) / (view + std::string(name) + ".png")).string();
      if (!cv::imwrite(path, *image)) throw Error("--save-pairs " + path + ": cannot write");
    }
  }
  std::fprintf(stderr, "handtrack calibrate: pair %d of %d taken (frame %d)\n", static_cast<int>(pairs.size()),
               o.wanted, f.index);
}

// Frames from a camera pair or a recorded sequence: a pair is taken whenever the board has
// held still in both views (StillBoardPicker), or on the space key.
std::vector<BoardPair> pairsFromVideo(StereoSource& source, cv::Size board, const LiveOptions& o,
                                      cv::Size& imageSize) {
  if (!o.saveDir.empty()) fs::create_directories(o.saveDir);
  const bool display = displayAvailableFromEnvironment();
  std::unique_ptr<LiveWindow> window;
  if (display) window = std::make_unique<LiveWindow>("handtrack calibrate");
  const StopSignals stop;
  StillBoardPicker picker;
  std::vector<BoardPair> pairs;
  StereoFrame f;
  int badRun = 0;
  while (static_cast<int>(pairs.size()) < o.wanted && stop.received() == 0) {
    const ReadStatus st = source.read(f);
    if (st == ReadStatus::kEnd) break;
    if (st == ReadStatus::kSkipped) {
      std::fprintf(stderr, "handtrack calibrate: warning: frame %d of %s unreadable%s\n", f.index,
                   source.describe().c_str(), source.problem().empty() ? "" : (" (" + source.problem() + ")").c_str());
      if (++badRun >= kMaxUnreadableInARow)
        throw Error(source.describe() + ": " + std::to_string(badRun) + " unreadable frames in a row; giving up");
      continue;
    }
    badRun = 0;
    checkSize(imageSize, f.left, source.describe() + " frame " + std::to_string(f.index) + " (left)");
    checkSize(imageSize, f.right, source.describe() + " frame " + std::to_string(f.index) + " (right)");
    const std::vector<cv::Point2f> l = findBoard(f.left, board, true), r = findBoard(f.right, board, true);
    bool take = picker.offer(l, r);
    int key = -1;
    if (window) {
      key = window->showAndKey(calibrationView(f, board, l, r, static_cast<int>(pairs.size()), o.wanted));
      if (key == ' ' && !take && !l.empty() && !r.empty()) {
        picker.taken(l, r);
        take = true;
      }
    }
    if (take) takePair(f, l, r, o, pairs);
    if (key == 27 || key == 'q') break;
  }
  return pairs;
}

void printCalibration(const StereoCalibration& c, const Chessboard& board, size_t offered, const std::string& out) {
  const cv::Size s = c.camera.imageSize();
  std::printf("handtrack calibrate: %zu pairs used of %zu, board %s inner corners of %.6g mm, images %dx%d\n",
              c.pairs.size(), offered, boardText(board.innerCorners).c_str(), board.squareMm, s.width, s.height);
  const char* names[2] = {"left ", "right"};
  const double rms[2] = {c.rmsLeftPx, c.rmsRightPx};
  for (int v = 0; v < 2; ++v) {
    const cv::Matx33d& K = c.camera.intrinsics(v).K;
    std::printf("  %s camera: fx %.2f fy %.2f cx %.2f cy %.2f px; RMS reprojection error %.3f px\n", names[v],
                K(0, 0), K(1, 1), K(0, 2), K(1, 2), rms[v]);
  }
  std::printf("  stereo: baseline %.2f mm; RMS reprojection error %.3f px; rectified epipolar error %.3f px "
              "(mean |y_left - y_right| of matched corners)\n",
              c.camera.baselineMm(), c.rmsStereoPx, c.epipolarPx);
  std::printf("  worst pairs:\n");
  for (const PairFit& p : worstPairs(c, 3))
    std::printf("    %s: RMS %.3f / %.3f px (left / right), epipolar %.3f px\n", p.name.c_str(), p.rmsLeftPx,
                p.rmsRightPx, p.epipolarPx);
  // The world frame is the left camera's (DESIGN.md); cameras given the other way round
  // still calibrate, with the "right" one to the left.
  if (c.camera.T()[0] > 0)
    std::printf("  warning: the camera given as right sits to the left of the one given as left (T x = %+.1f "
                "mm): swap --left and --right (or the camera indices) and calibrate again\n",
                c.camera.T()[0]);
  if (std::max(c.rmsLeftPx, c.rmsRightPx) > 1.0 || c.epipolarPx > 1.0)
    std::printf("  over 1 px: re-take the worst pairs (board flat, sharp, still, and filling more of the view)\n");
  std::printf("  written to %s\n", out.c_str());
}

}  // namespace

void addCalibrateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate", "calibrate a stereo camera from chessboard pairs");
  struct Options {
    std::string left, right, board, out, sequence, saveDir;
    std::vector<int> cameras;
    double squareMm = 0, cameraTimeoutS = 5.0;
    int pairs = 15;
  };
  auto o = std::make_shared<Options>();
  auto* l = cmd->add_option("--left", o->left, "left images: a folder or a pattern such as 'DIR/left*.jpg'");
  auto* r = cmd->add_option("--right", o->right, "right images, paired with the left ones in sorted order");
  auto* cam = cmd->add_option("--camera", o->cameras, "two live cameras: left and right device index")->expected(2);
  auto* seq = cmd->add_option("--sequence", o->sequence,
                              "a recorded sequence folder (`handtrack record`): pairs taken where the board held still");
  cmd->add_option("--camera-timeout", o->cameraTimeoutS, "seconds to wait for a live camera's frame")
      ->check(CLI::PositiveNumber)->capture_default_str();
  cmd->add_option("--pairs", o->pairs, "live or recorded: stop after this many pairs")
      ->check(CLI::Range(kMinCalibrationPairs, 1000))->capture_default_str();
  cmd->add_option("--save-pairs", o->saveDir, "live or recorded: also write the pairs taken to this folder");
  cmd->add_option("--board", o->board, "inner corners of the chessboard, COLSxROWS (e.g. 9x6)")->required();
  cmd->add_option("--square-size", o->squareMm, "side of one square in mm")->required()->check(CLI::PositiveNumber);
  cmd->add_option("--out", o->out, "calibration file to write (the project's calib.yml format)")->required();
  l->needs(r);
  r->needs(l);
  l->excludes(cam)->excludes(seq);
  cam->excludes(seq);
  cmd->callback([o] {
    const Chessboard board{parseBoardSize(o->board), o->squareMm};
    checkWritable(o->out, "--out");
    cv::Size imageSize;
    std::vector<BoardPair> pairs;
    size_t offered = 0;
    if (!o->left.empty()) {
      pairs = pairsFromFiles(o->left, o->right, board.innerCorners, imageSize, offered);
    } else if (o->cameras.size() == 2 || !o->sequence.empty()) {
      InputOptions in;
      in.sequence = o->sequence;
      in.cameras = o->cameras;
      in.cameraTimeoutS = o->cameraTimeoutS;
      const auto source = readAhead(openInput(in), liveTimeoutMs(in));
      pairs = pairsFromVideo(*source, board.innerCorners, {o->pairs, o->saveDir}, imageSize);
      offered = pairs.size();
    } else {
      throw Error("no images: give --left and --right, --camera I J, or --sequence DIR");
    }
    if (pairs.empty())
      throw Error("no pair shows a " + boardText(board.innerCorners) +
                  " board in both views (--board counts inner corners, where four squares meet: columns x rows)");
    if (static_cast<int>(pairs.size()) < kMinCalibrationPairs && o->left.empty())
      throw Error("only " + std::to_string(pairs.size()) + " pair" + (pairs.size() == 1 ? "" : "s") +
                  " taken before the input ended or was stopped: at least " + std::to_string(kMinCalibrationPairs) +
                  " are needed, better 10-20 with the board held still at different angles and distances");
    if (static_cast<int>(pairs.size()) < kMinCalibrationPairs)
      throw Error("only " + std::to_string(pairs.size()) + " of " + std::to_string(offered) + " pairs usable" +
                  " (the board found in both views): at least " + std::to_string(kMinCalibrationPairs) +
                  " are needed, better 10-20 at different angles and distances");
    const StereoCalibration c = calibrateStereo(pairs, board, imageSize);
    c.camera.save(o->out);
    printCalibration(c, board, offered, o->out);
  });
}

namespace {

struct RecordOptions {
  InputOptions input;
  std::string out, calib;
  int frames = 0;
  bool show = false;
};

struct RecordResult {
  std::vector<int> dropped;  // the input's frame numbers not written
  double seconds = 0;        // from the first frame read to the end
  int stoppedBy = 0;         // the signal that stopped it, or 0
};

// Why a frame that was read is not written ("" when it is fine): the views' sizes differ,
// or differ from the calibration's (or the first frame's).
std::string sizeProblem(const StereoFrame& f, cv::Size expected) {
  if (f.left.size() == f.right.size() && (expected.empty() || f.left.size() == expected)) return {};
  const std::string sizes = "image size " + std::to_string(f.left.cols) + "x" + std::to_string(f.left.rows) +
                            " / " + std::to_string(f.right.cols) + "x" + std::to_string(f.right.rows);
  if (expected.empty()) return sizes + ": left and right differ";
  return sizes + ", expected " + std::to_string(expected.width) + "x" + std::to_string(expected.height);
}

RecordResult recordFrames(StereoSource& source, SequenceWriter& writer, cv::Size size, const RecordOptions& o) {
  std::unique_ptr<LiveWindow> window;
  if (o.show) window = std::make_unique<LiveWindow>("handtrack record");
  const StopSignals stop;
  RecordResult r;
  Clock::time_point start{};
  int badRun = 0;
  StereoFrame f;
  while ((o.frames == 0 || writer.written() < o.frames) && stop.received() == 0) {
    ReadStatus st;
    try {
      st = source.read(f);
    } catch (const Error& e) {  // a camera that stopped: say what was kept
      throw Error(std::string(e.what()) + "; stopping. " + std::to_string(writer.written()) + " frames are in " + o.out);
    }
    if (start == Clock::time_point{}) start = Clock::now();
    if (st == ReadStatus::kEnd) break;
    const std::string why = st == ReadStatus::kSkipped ? source.problem() : sizeProblem(f, size);
    if (st == ReadStatus::kSkipped || !why.empty()) {
      r.dropped.push_back(f.index);
      std::fprintf(stderr, "handtrack record: warning: frame %d of %s dropped (%s)\n", f.index,
                   source.describe().c_str(), why.empty() ? "unreadable" : why.c_str());
      if (++badRun >= kMaxUnreadableInARow)
        throw Error(source.describe() + ": " + std::to_string(badRun) + " failed frames in a row; giving up. " +
                    std::to_string(writer.written()) + " frames are in " + o.out);
      continue;
    }
    badRun = 0;
    if (size.empty()) size = f.left.size();
    writer.write(f.left, f.right, f.index, std::chrono::duration<double, std::milli>(Clock::now() - start).count());
    if (window) {
      cv::Mat both;
      cv::hconcat(f.left, f.right, both);
      if (!window->show(both)) break;
    }
  }
  if (start != Clock::time_point{}) r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  r.stoppedBy = stop.received();
  return r;
}

void printRecordSummary(const RecordResult& r, const SequenceWriter& w, bool calibrated) {
  if (r.stoppedBy != 0) std::fprintf(stderr, "handtrack record: stopped by %s\n", StopSignals::name(r.stoppedBy).c_str());
  std::string list;
  for (size_t i = 0; i < r.dropped.size() && i < 10; ++i)
    list += (i ? ", " : r.dropped.size() == 1 ? ": frame " : ": frames ") + std::to_string(r.dropped[i]);
  if (r.dropped.size() > 10) list += ", ...";
  std::fprintf(stderr, "handtrack record: %d stereo frames written to %s (%zu dropped%s) in %.1f s, %.1f frames/s%s\n",
               w.written(), w.dir().c_str(), r.dropped.size(), list.c_str(), r.seconds,
               r.seconds > 0 ? w.written() / r.seconds : 0.0,
               calibrated ? "; calib.yml written" : "; no calibration (give --calib to add one)");
}

}  // namespace

void addRecordCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("record", "save what the cameras see as a stereo sequence folder");
  auto o = std::make_shared<RecordOptions>();
  addInputOptions(cmd, o->input);
  cmd->add_option("--out", o->out, "sequence folder to write (left/, right/, timestamps.csv, calib.yml)")->required();
  cmd->add_option("--calib", o->calib, "calibration to copy into the folder (default: a --sequence's own)");
  cmd->add_option("--frames", o->frames, "stop after this many frames (default: the input's end, or Ctrl-C)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--show", o->show, "show both views while recording (when a display exists)");
  cmd->callback([o] {
    std::string calibPath = o->calib;
    if (calibPath.empty() && !o->input.sequence.empty() && fs::exists(fs::path(o->input.sequence) / "calib.yml"))
      calibPath = (fs::path(o->input.sequence) / "calib.yml").string();
    std::optional<StereoCamera> camera;
    if (!calibPath.empty()) camera = StereoCamera::load(calibPath);
    const auto source = readAhead(openInput(o->input), liveTimeoutMs(o->input));
    SequenceWriter writer(o->out, camera ? &*camera : nullptr);
    const RecordResult r = recordFrames(*source, writer, camera ? camera->imageSize() : cv::Size(), *o);
    printRecordSummary(r, writer, camera.has_value());
  });
}

}  // namespace handtrack::cli
