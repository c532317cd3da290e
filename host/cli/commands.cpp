#include "commands.hpp"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>

#ifdef HANDTRACK_HAVE_MPI
#include "handtrack/rating/mpi_rating.hpp"
#endif
#include "handtrack/common/errors.hpp"
#include "handtrack/eval/evaluation.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/camera/sequence_io.hpp"
#include "handtrack/common/stop_signal.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/cli/track_session.hpp"

namespace handtrack::cli {

void addInputOptions(CLI::App* cmd, InputOptions& o) {
  auto* seq = cmd->add_option("--sequence", o.sequence, "stereo sequence folder (left/, right/, calib.yml)");
  auto* l = cmd->add_option("--left", o.left, "left video or image pattern (e.g. left/%06d.png)");
  auto* r = cmd->add_option("--right", o.right, "right video or image pattern");
  auto* sbs = cmd->add_option("--sbs", o.sbs, "side-by-side stereo video (left view in the left half)");
  auto* cam = cmd->add_option("--camera", o.cameras, "two live cameras: left and right device index")->expected(2);
  cmd->add_option("--camera-timeout", o.cameraTimeoutS,
                  "seconds to wait for a live camera's frame before stopping")
      ->check(CLI::PositiveNumber)->capture_default_str();
  l->needs(r);
  r->needs(l);
  seq->excludes(l)->excludes(sbs)->excludes(cam);
  sbs->excludes(l)->excludes(cam);
  cam->excludes(l);
}

std::unique_ptr<StereoSource> openInput(const InputOptions& o) {
  if (!o.sequence.empty()) return openSequenceDir(o.sequence);
  if (!o.left.empty()) return openVideoPair(o.left, o.right);
  if (!o.sbs.empty()) return openSideBySide(o.sbs);
  if (o.cameras.size() == 2) return openCameraPair(o.cameras[0], o.cameras[1]);
  throw Error("no input: give --sequence, --left/--right, --sbs or --camera");
}

int liveTimeoutMs(const InputOptions& o) {
  return o.cameras.size() == 2 ? static_cast<int>(o.cameraTimeoutS * 1000) : 0;
}

void checkWritable(const std::string& path, const std::string& what) {
  std::ofstream probe(path, std::ios::app);
  if (!probe) throw Error(what + " " + path + ": cannot open for writing");
}

namespace {

struct HandOptions {
  std::string file;
  std::string side;
  double scale = 0;  // 0: as in the file
  std::string thumb;  // tracked | fixed; empty: as in the file
  std::vector<double> shape;  // finger length, palm width, palm length, thumb length; empty: as in the file
};

void addHandOptions(CLI::App* cmd, HandOptions& h) {
  cmd->add_option("--hand", h.file, "hand model YAML (default: the embedded average hand)");
  cmd->add_option("--hand-side", h.side, "right or left (a left hand mirrors the model)")
      ->check(CLI::IsMember({"right", "left"}));
  cmd->add_option("--hand-scale", h.scale, "multiply every size of the hand model");
  cmd->add_option("--thumb", h.thumb,
                  "tracked (17 DOF) or fixed at rest, the paper's 14-DOF model (default: the hand "
                  "file's thumb.mode, tracked in the embedded hand)")
      ->check(CLI::IsMember({"tracked", "fixed"}));
  cmd->add_option("--hand-shape", h.shape,
                  "the hand's proportions as factors of the file's: finger length, palm width, palm "
                  "length, thumb length (e.g. 1.1,0.9,1,1); kept while tracking")
      ->delimiter(',')->expected(4)->check(CLI::PositiveNumber);
}

HandModel loadHand(const HandOptions& h) {
  HandModel m = h.file.empty() ? HandModel::defaultModel() : HandModel::load(h.file);
  if (!h.side.empty()) m = m.withSide(h.side == "left" ? HandSide::kLeft : HandSide::kRight);
  if (h.scale != 0) m = m.withScale(h.scale);
  if (!h.thumb.empty()) m = m.withThumbTracked(h.thumb == "tracked");
  if (!h.shape.empty()) {
    // A shape given by hand is kept, as a fitted one is (the shape fit does not move it).
    HandGeometry g = m.withShape({h.shape[0], h.shape[1], h.shape[2], h.shape[3]}).geometry();
    g.shapeFitted = true;
    m = HandModel(g);
  }
  return m;
}

}  // namespace

void addSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("synth", "render a synthetic stereo sequence with ground truth");
  auto o = std::make_shared<SynthOptions>();
  auto hand = std::make_shared<HandOptions>();
  auto background = std::make_shared<std::string>("plain");
  cmd->add_option("--out", o->outDir, "output folder (left/, right/, calib.yml, truth.jsonl)")->required();
  cmd->add_option("--frames", o->frames, "number of stereo frames")->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of skin tone, background, noise and motion phases")->capture_default_str();
  cmd->add_option("--motion", o->motion, "transitions | sweep")->capture_default_str();
  cmd->add_option("--background", *background, "plain | clutter")->capture_default_str();
  cmd->add_option("--noise", o->render.noiseSigma, "Gaussian sensor noise sigma, grey levels")->capture_default_str();
  cmd->add_flag("--depth", o->writeDepth, "also write depth/{left,right}/NNNNNN.png (uint16 mm)");
  auto absent = std::make_shared<std::string>();
  cmd->add_option("--absent", *absent,
                  "frames A-B (inclusive) without the hand, as if it left the view; their "
                  "truth lines say valid: false");
  auto distractor = std::make_shared<bool>(false);
  cmd->add_flag("--distractor", *distractor,
                "a face-sized skin-coloured ellipsoid stays in view behind the hand");
  auto forearm = std::make_shared<bool>(false);
  cmd->add_flag("--forearm", *forearm,
                "a bare forearm joined to the wrist (short sleeves), its wrist bending; not "
                "part of the truth");
  cmd->add_option("--skin-objects", o->render.skinObjects,
                  "wood, cardboard and beige panels (skin hues) in the background")
      ->check(CLI::NonNegativeNumber);
  auto balance = std::make_shared<std::string>();
  cmd->add_option("--white-balance", *balance,
                  "B,G,R gains of the camera's white balance (indoor light: 0.75,1,1.2)");
  cmd->add_option("--skin-value", o->render.skinValue,
                  "the skin's HSV value 0..1 (0.35: dark skin); default: the seed's tone")
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--roll", o->rollDeg,
                  "turn the whole motion this many degrees about the left camera's axis (180: "
                  "the hand and forearm come in from the top)")
      ->capture_default_str();
  auto converge = std::make_shared<double>(0.0);
  cmd->add_option("--converge", *converge,
                  "the cameras this many degrees apart, both turned toward a point 450 mm ahead "
                  "(0: side by side, 90 mm apart)")
      ->capture_default_str();
  addHandOptions(cmd, *hand);
  cmd->callback([o, hand, background, absent, distractor, forearm, balance, converge] {
    o->render.background = parseBackground(*background);
    if (!balance->empty()) o->render.whiteBalance = parseWhiteBalance(*balance);
    if (!absent->empty()) parseAbsentRange(*absent, *o);
    if (*distractor) o->render.distractor = Distractor{};
    if (*forearm) o->forearm = Forearm{};
    const HandModel model = loadHand(*hand);
    const int n = writeSyntheticSequence(*o, model, convergingSyntheticCamera(*converge));
    std::cerr << "handtrack synth: wrote " << n << " stereo frames to " << o->outDir << "\n";
  });
}

namespace {

struct TrackCliOptions {
  InputOptions input;
  std::string calib, intrinsics, extrinsics, config;
  double squareSizeMm = 0;
  int particles = 0;  // 0: as in the config
  long long seed = -1;
  // Made when the command line is declared, before it is parsed: the program's start.
  TrackOptions track = [] {
    TrackOptions t;
    t.programStart = std::chrono::steady_clock::now();
    return t;
  }();
  HandOptions hand;
  std::string saveHand;  // write the fitted hand model here at the end
  bool fitHand = false;  // fit the hand's size (size.fit)
};

void addTrackOptions(CLI::App* cmd, TrackCliOptions& o) {
  addInputOptions(cmd, o.input);
  auto* calib = cmd->add_option("--calib", o.calib, "calibration file (default: SEQUENCE/calib.yml)");
  auto* intr = cmd->add_option("--intrinsics", o.intrinsics, "OpenCV stereo_calib intrinsics.yml (with --extrinsics)");
  auto* extr = cmd->add_option("--extrinsics", o.extrinsics, "OpenCV stereo_calib extrinsics.yml");
  cmd->add_option("--square-size", o.squareSizeMm, "chessboard square in mm (stereo_calib's T is in squares)");
  intr->needs(extr);
  extr->needs(intr);
  calib->excludes(intr);
  cmd->add_option("--out", o.track.outPath, "JSON Lines output, one object per frame")->required();
  cmd->add_option("--particles", o.particles, "number of particles (default 3000)");
  cmd->add_option("--seed", o.seed, "seed of the particle filter");
  cmd->add_option("--backend", o.track.backend,
                  "cpu (all cores) | reference (single-threaded oracle) | opencl | auto (OpenCL if usable)")
      ->capture_default_str();
  cmd->add_option("--device", o.track.opencl.device, "OpenCL device: index, P:D, or part of its name (see `handtrack devices`)");
  cmd->add_option("--kernel-dir", o.track.opencl.kernelDir, "load the OpenCL kernels from this folder instead of the embedded ones");
  cmd->add_option("--config", o.config, "tracker config YAML (overrides the embedded defaults)");
  cmd->add_option("--max-frames", o.track.maxFrames, "stop after this many frames");
  cmd->add_option("--palm-model", o.track.palmModel,
                  "palm detector network (ONNX) that finds the hand; none: find it on skin blobs alone "
                  "(default: models/palm_detection/palm_detection_full.onnx)");
  cmd->add_option("--skin-sample", o.track.skinSample, "X,Y,W,H: learn the skin colour from this region of the first left frame");
  cmd->add_option("--fps", o.track.fps, "frame rate of file input, for time_ms")->capture_default_str();
  cmd->add_flag("!--no-progress", o.track.progress, "no progress line on stderr");
  cmd->add_option("--robot", o.track.robotFile, "robot hand YAML (default: the embedded Gifu Hand III; see config/)");
  cmd->add_option("--csv", o.track.csvPath, "also write a CSV file (state, keypoints, robot joints)");
  cmd->add_option("--udp", o.track.udpTarget, "also stream one JSON datagram per frame to HOST:PORT");
  cmd->add_option("--overlay", o.track.overlayPath, "overlay of the model on both views: FILE.mp4 / FILE.avi, or a folder for PNGs");
  cmd->add_flag("--show", o.track.show, "show the overlay live (when a display exists)");
  cmd->add_option("--record", o.track.recordDir,
                  "also save the frames read as a sequence folder (left/, right/, calib.yml, timestamps.csv), "
                  "to track again later or to attach to a bug report");
  cmd->add_flag("--timings", o.track.timings, "print where the run's time went, stage by stage");
  cmd->add_flag("--pipeline", o.track.pipeline,
                "live cameras: read the next frame before tracking this one, so that its cue images are made "
                "while this one is rated (more frames/s, a frame more of latency; files always do)");
  cmd->add_option("--mpi-timeout", o.track.mpiTimeoutS,
                  "under mpirun: seconds rank 0 waits for a rank's ratings before rating alone")
      ->check(CLI::PositiveNumber)->capture_default_str();
  addHandOptions(cmd, o.hand);
  cmd->add_flag("--fit-hand", o.fitHand,
                "fit the size of the user's hand while tracking (frozen after 60 well-explained frames)");
  cmd->add_option("--save-hand", o.saveHand,
                  "fit the hand's size and write the hand model with it to this YAML file at the end "
                  "(reuse with --hand)");
}

void saveFittedHand(const HandModel& model, const TrackSummary& s, const std::string& path) {
  HandGeometry g = model.withShape(s.handShape).geometry();
  g.scale = s.handScale;
  g.sizeFitted = s.handSizeSettled;
  g.shapeFitted = s.handShapeSettled;
  std::ofstream out(path, std::ios::trunc);
  out << HandModel(g).toYaml();
  if (!out) throw Error("--save-hand " + path + ": cannot write");
  std::fprintf(stderr,
               "handtrack track: hand model with scale %.3f, finger length %.3f, palm width %.3f, palm length %.3f, "
               "thumb length %.3f written to %s%s\n",
               g.scale, g.shape.fingerLength, g.shape.palmWidth, g.shape.palmLength, g.shape.thumbLength, path.c_str(),
               g.sizeFitted ? "" : " (the size fit had not settled: tracking with it fits the size again)");
}

StereoCamera loadCamera(const TrackCliOptions& o, StereoSource& source) {
  if (!o.calib.empty()) return StereoCamera::load(o.calib);
  if (!o.intrinsics.empty()) {
    if (!(o.squareSizeMm > 0))
      throw Error("--square-size: give the chessboard square size in mm (stereo_calib writes T in squares)");
    // stereo_calib records no image size: take it from the first frame.
    StereoFrame first;
    auto probe = source.read(first);
    if (probe != ReadStatus::kFrame) throw Error(source.describe() + ": cannot read a first frame to size the calibration");
    return StereoCamera::loadStereoCalibPair(o.intrinsics, o.extrinsics, o.squareSizeMm, first.left.size());
  }
  if (!o.input.sequence.empty())
    return StereoCamera::load((std::filesystem::path(o.input.sequence) / "calib.yml").string());
  throw Error("no calibration: give --calib FILE or --intrinsics/--extrinsics");
}

TrackerConfig loadConfig(const TrackCliOptions& o) {
  TrackerConfig c = o.config.empty() ? defaultTrackerConfig() : loadTrackerConfig(o.config);
  if (o.particles > 0) c.filter.particles = o.particles;
  if (o.seed >= 0) c.filter.seed = static_cast<uint64_t>(o.seed);
  return c;
}

void printTrackSummary(const TrackSummary& s, const TrackerConfig& c, bool printTimings) {
  std::fprintf(stderr,
               "handtrack track: %d frames (%d unreadable skipped, %d without a valid hand) with "
               "%d particles on %s: %.2f frames/s; latency p50 %.1f ms, p95 %.1f ms, p99 %.1f ms\n",
               s.frames, s.skipped, s.invalid, c.filter.particles, s.backendName.c_str(), s.fps(),
               s.latencyPercentile(50), s.latencyPercentile(95), s.latencyPercentile(99));
  if (!s.recordedTo.empty())
    std::fprintf(stderr, "handtrack track: %d frames recorded to %s\n", s.recorded, s.recordedTo.c_str());
  if (s.mpiCommunicationMs > 0 && s.frames > 0)
    std::fprintf(stderr, "handtrack track: MPI communication %.2f ms and %.0f kB a frame\n",
                 s.mpiCommunicationMs / s.frames, s.mpiCommunicationBytes / s.frames / 1000.0);
  if (s.firstValidMs >= 0)
    std::fprintf(stderr,
                 "handtrack track: first valid estimate %.0f ms after the first frame was read, %.0f ms "
                 "after the program started (setup before it %.0f ms)\n",
                 s.firstValidMs, s.firstValidSinceStartMs, s.setupMs);
  if (s.timings.frames > 0 && printTimings)
    std::fputs(formatStageTimings(s.timings, s.seconds).c_str(), stderr);
}

}  // namespace

void addTrackCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("track", "track a hand in a stereo sequence, video or live cameras");
  auto o = std::make_shared<TrackCliOptions>();
  addTrackOptions(cmd, *o);
  cmd->callback([o] {
    TrackerConfig config = loadConfig(*o);
    // --thumb wins over the config's hand.thumb, which wins over the hand file.
    if (!o->hand.thumb.empty())
      config.hand.thumb = o->hand.thumb == "tracked" ? HandParams::Thumb::kTracked : HandParams::Thumb::kFixed;
    const HandModel model = withHandParams(loadHand(o->hand), config.hand);
    // A hand whose size was fitted before keeps it unless a fit is asked for again (nor is
    // it fitted again of itself); --hand-scale always fixes the size.
    const auto keepSize = [&config] {
      config.size.fit = false;
      config.size.autoFitFrames = 0;
    };
    if (model.geometry().sizeFitted) keepSize();
    if (o->fitHand || !o->saveHand.empty()) config.size.fit = true;
    if (o->hand.scale != 0) keepSize();
#ifdef HANDTRACK_HAVE_MPI
    // Ranks sharing a machine share out its OpenCL devices unless --device says which.
    if (mpiSize() > 1) o->track.opencl.deviceRotation = mpiLocalRank();
    // Under mpirun, ranks other than 0 only rate: rank 0 reads, tracks and writes.
    if (mpiSize() > 1 && mpiRank() != 0) {
      const std::unique_ptr<RatingBackend> local = makeBackend(o->track.backend, model, config.rating, o->track.opencl);
      serveRatings(*local);
      return;
    }
    // However rank 0 ends, the other ranks are told to stop.
    struct StopRanks {
      ~StopRanks() { stopRatingRanks(timeoutS); }
      double timeoutS;
    } stopRanks{o->track.mpiTimeoutS};
#endif
    if (!o->saveHand.empty()) checkWritable(o->saveHand, "--save-hand");
    std::unique_ptr<StereoSource> source = openInput(o->input);
    StereoCamera camera = loadCamera(*o, *source);
    if (!o->intrinsics.empty()) source = openInput(o->input);  // rewind past the probe frame
    source = readAhead(std::move(source), liveTimeoutMs(o->input));
    const StopSignals stop;
    TrackOptions to = o->track;
    to.stopRequested = [&stop] { return stop.received(); };
    const TrackSummary s = runTracking(*source, camera, model, config, to);
    if (s.stoppedBy != 0)
      std::fprintf(stderr, "\nhandtrack track: stopped by %s after %d frames; %s is complete\n",
                   StopSignals::name(s.stoppedBy).c_str(), s.frames, to.outPath.c_str());
    printTrackSummary(s, config, o->track.timings);
    if (!o->saveHand.empty()) saveFittedHand(model, s, o->saveHand);
  });
}

void addDevicesCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("devices", "list the OpenCL platforms and devices");
  cmd->callback([] {
    for (const OpenClDeviceInfo& d : listOpenClDevices())
      std::printf("%d:%d  %s / %s  (%s, %u compute units, %.1f GiB, %s%s)\n", d.platform, d.device,
                  d.platformName.c_str(), d.deviceName.c_str(), d.type.c_str(), d.computeUnits,
                  d.globalMemBytes / 1073741824.0, d.version.c_str(), d.fp64 ? ", fp64" : ", no fp64");
  });
}

void addEvalCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "score a tracking output against ground truth");
  auto truth = std::make_shared<std::string>(), estimate = std::make_shared<std::string>();
  auto plots = std::make_shared<std::string>(), json = std::make_shared<std::string>();
  auto threshold = std::make_shared<double>(EvalOptions{}.convergeThresholdRad2);
  cmd->add_option("--truth", *truth, "ground truth JSON Lines (truth.jsonl)")->required();
  cmd->add_option("--estimate", *estimate, "tracker output JSON Lines")->required();
  cmd->add_option("--plots", *plots, "folder for PNG plots (per DOF, error over time)");
  cmd->add_option("--json", *json, "write the report as JSON to this file");
  cmd->add_option("--converge-threshold", *threshold, "mean squared theta_MCP error (rad^2) that counts as converged")
      ->capture_default_str();
  cmd->callback([=] {
    const auto t = readJsonLines(*truth);
    const auto e = readJsonLines(*estimate);
    EvalOptions opt;
    opt.convergeThresholdRad2 = *threshold;
    const EvalReport report = evaluate(t, e, opt);
    std::cout << formatReport(report);
    if (!plots->empty()) writePlots(t, e, report, *plots);
    if (!json->empty()) {
      std::ofstream out(*json);
      if (!out) throw Error(*json + ": cannot open for writing");
      out << reportToJson(report).dump(2) << "\n";
    }
  });
}

void addDemoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "generate a synthetic stereo sequence, track it and score it");
  auto dir = std::make_shared<std::string>("handtrack-demo");
  auto frames = std::make_shared<int>(300);
  auto particles = std::make_shared<int>(0);
  auto background = std::make_shared<std::string>("plain");
  auto noise = std::make_shared<double>(0.0);
  auto motion = std::make_shared<std::string>("transitions");
  cmd->add_option("--out", *dir, "working folder (sequence, estimate.jsonl, plots)")->capture_default_str();
  cmd->add_option("--frames", *frames, "frames to generate")->capture_default_str();
  cmd->add_option("--particles", *particles, "particles (default 3000)");
  cmd->add_option("--motion", *motion, "transitions | sweep")->capture_default_str();
  cmd->add_option("--background", *background, "plain | clutter")->capture_default_str();
  cmd->add_option("--noise", *noise, "sensor noise sigma")->capture_default_str();
  cmd->callback([=] {
    namespace fs = std::filesystem;
    const HandModel model = HandModel::defaultModel();
    SynthOptions so;
    so.outDir = (fs::path(*dir) / "sequence").string();
    so.frames = *frames;
    so.motion = *motion;
    so.render.background = parseBackground(*background);
    so.render.noiseSigma = *noise;
    std::cerr << "handtrack demo: rendering " << *frames << " stereo frames (" << *motion << ", "
              << *background << " background) into " << so.outDir << "\n";
    writeSyntheticSequence(so, model, defaultSyntheticCamera());
    TrackerConfig config = defaultTrackerConfig();
    if (*particles > 0) config.filter.particles = *particles;
    TrackOptions to;
    to.outPath = (fs::path(*dir) / "estimate.jsonl").string();
    auto source = readAhead(openSequenceDir(so.outDir));
    const TrackSummary s = runTracking(*source, StereoCamera::load((fs::path(so.outDir) / "calib.yml").string()),
                                       model, config, to);
    printTrackSummary(s, config, true);
    const auto truth = readJsonLines((fs::path(so.outDir) / "truth.jsonl").string());
    const auto est = readJsonLines(to.outPath);
    const EvalReport report = evaluate(truth, est, EvalOptions{});
    writePlots(truth, est, report, (fs::path(*dir) / "plots").string());
    std::cout << formatReport(report);
    std::cout << "plots in " << (fs::path(*dir) / "plots").string() << ", estimate in " << to.outPath << "\n";
  });
}


}  // namespace handtrack::cli
