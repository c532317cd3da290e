// The perf harness: rating throughput of each backend (particle-views per second), a whole
// tracker frame (frames per second at 3000 particles, both views, 320x240), and the cue
// images. Workloads come from handtrack::makeWorkload, the same ones the tests use.
#include <benchmark/benchmark.h>

#include <cstdlib>
#include <opencv2/videoio.hpp>
#include <string>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/rating/opencl_backend.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/cues/palm_detector.hpp"
#include "handtrack/cues/pixel_budget.hpp"
#include "handtrack/cli/track_session.hpp"
#include "handtrack/cues/stereo_matching.hpp"
#include "handtrack/filter/tracker.hpp"
#include "handtrack/filter/stereo_depth_check.hpp"
#include "handtrack/synth/workload.hpp"

namespace {

using namespace handtrack;

const Workload& workload() {
  static const Workload w = makeWorkload(WorkloadSpec{});
  return w;
}

// The default rating parameters, rating every rowStep-th row.
RatingParams ratingOnRows(int rowStep) {
  RatingParams p = workload().config.rating;
  p.zbuffer.rowStep = rowStep;
  return p;
}

// The OpenCL device named by HANDTRACK_BENCH_DEVICE (default: the first), quietly.
OpenClOptions benchDevice() {
  OpenClOptions o;
  const char* d = std::getenv("HANDTRACK_BENCH_DEVICE");
  o.device = d ? d : "";
  // Row masks as wide as the workload's images, as track builds them (its widest size).
  o.maxImageWidth = workload().config.cues.processing.width;
  o.verbose = false;
  return o;
}

void rateBatch(benchmark::State& state, RatingBackend& backend) {
  const Workload& w = workload();
  std::vector<ParticleRating> out;
  backend.rate(w.particles, w.views(), out);  // warm-up: buffers sized once
  for (auto _ : state) {
    backend.rate(w.particles, w.views(), out);
    benchmark::DoNotOptimize(out.data());
  }
  const double pv = static_cast<double>(w.particles.size() * 2);
  state.counters["particle_views/s"] = benchmark::Counter(pv, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["stereo_frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Rating_Reference(benchmark::State& state) {
  ReferenceBackend b(workload().model, workload().config.rating);
  rateBatch(state, b);
}
BENCHMARK(BM_Rating_Reference)->Unit(benchmark::kMillisecond)->UseRealTime();

// The C++ row-mask rater (the kernel's algorithm, compiled by the host compiler) on one
// thread and on all: the CPU speed reference the kernels are compared with.
void BM_Rating_CpuRows(benchmark::State& state) {
  ParallelCpuBackend b(workload().model, ratingOnRows(static_cast<int>(state.range(1))),
                       static_cast<int>(state.range(0)));
  rateBatch(state, b);
}
BENCHMARK(BM_Rating_CpuRows)
    ->ArgNames({"threads", "step"})
    ->Args({1, 1})->Args({1, 2})->Args({1, 4})->Args({0, 1})->Args({0, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// OpenCL on the device named by HANDTRACK_BENCH_DEVICE (default: the first), one
// benchmark per work-group size, band height (rows per work-item; 0: whole views) and row
// step of the rating lattice.
void BM_Rating_OpenCl(benchmark::State& state) {
  OpenClOptions o = benchDevice();
  o.workGroupSize = static_cast<int>(state.range(0));
  o.bandRows = static_cast<int>(state.range(1));
  OpenClBackend b(workload().model, ratingOnRows(static_cast<int>(state.range(2))), o);
  state.SetLabel(b.name());
  rateBatch(state, b);
}
BENCHMARK(BM_Rating_OpenCl)
    ->ArgNames({"wg", "band", "step"})
    ->Args({1, 0, 1})->Args({8, 0, 1})->Args({32, 0, 1})->Args({8, 8, 1})->Args({8, 32, 1})
    ->Args({8, 0, 2})->Args({8, 0, 4})->Args({1, 0, 2})->Args({1, 0, 4})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// A tracker frame (default config, both views) against the hand's distance (range(0), mm),
// with the default pixel budget (range(1) = 1) or at the full processing size (0): the
// budget's images are the size that track would choose for that hand.
void BM_TrackerFrame_Distance(benchmark::State& state) {
  WorkloadSpec spec;
  spec.depthMm = static_cast<double>(state.range(0));
  const TrackerConfig defaults = defaultTrackerConfig();
  if (state.range(1) != 0) {
    const Workload probe = makeWorkload(WorkloadSpec{.particles = 1, .depthMm = spec.depthMm});
    const double box = handBoxPixels(probe.camera, probe.model.keypoints(probe.truth), defaults.cues.processing);
    const PixelBudget& b = defaults.cues.budget;
    const int step = budgetStep(b, box, 0, maxBudgetStep(b, defaults.cues.processing, probe.camera.imageSize()));
    spec.processing = sizeAtStep(defaults.cues.processing, step);
  }
  const Workload w = makeWorkload(spec);
  OpenClBackend b(w.model, w.config.rating, benchDevice());
  TrackerConfig c = w.config;
  c.init.iterations = 1;
  Tracker t(w.model, c, b);
  t.track(w.cues[0], w.cues[1]);  // initialisation
  for (auto _ : state) benchmark::DoNotOptimize(t.track(w.cues[0], w.cues[1]));
  state.SetLabel(std::to_string(w.cues[0].skin.cols) + "x" + std::to_string(w.cues[0].skin.rows));
  state.counters["frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TrackerFrame_Distance)
    ->ArgNames({"mm", "budget"})
    ->ArgsProduct({{300, 450, 600, 900}, {1, 0}})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// One tracker frame on the still workload frame: the default config (diffuse, rate both
// views, weights, mean, resample) with range(0) iterations and range(1) as the row step.
void trackerFrame(benchmark::State& state, RatingBackend& b) {
  const Workload& w = workload();
  TrackerConfig c = w.config;
  c.init.iterations = 1;
  c.filter.iterationsPerFrame = static_cast<int>(state.range(0));
  c.rating.zbuffer.rowStep = static_cast<int>(state.range(1));
  Tracker t(w.model, c, b);
  t.track(w.cues[0], w.cues[1]);  // initialisation
  for (auto _ : state) benchmark::DoNotOptimize(t.track(w.cues[0], w.cues[1]));
  state.counters["frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_TrackerFrame_Cpu(benchmark::State& state) {
  ParallelCpuBackend b(workload().model, ratingOnRows(static_cast<int>(state.range(1))));
  trackerFrame(state, b);
}
BENCHMARK(BM_TrackerFrame_Cpu)
    ->ArgNames({"iterations", "step"})->Args({2, 1})->Args({2, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_TrackerFrame_OpenCl(benchmark::State& state) {
  OpenClBackend b(workload().model, ratingOnRows(static_cast<int>(state.range(1))), benchDevice());
  state.SetLabel(b.name());
  trackerFrame(state, b);
}
BENCHMARK(BM_TrackerFrame_OpenCl)
    ->ArgNames({"iterations", "step"})->Args({2, 1})->Args({2, 2})->Args({1, 1})->Args({1, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

// A moving hand: the first 61 frames of the 300-frame `transitions` sequence (seed 1: the
// initial hold, open to fist and back, open to pointing), rendered once. Each benchmark
// iteration finds the hand on frame 0 (not timed: 40 initialising iterations) and tracks
// the 60 frames after it with the default config; frames/s counts those. Unlike
// BM_TrackerFrame (one still frame, a particle cloud collapsed on it) the cloud here
// follows posture changes, as in a real run.
struct MovingClip {
  HandModel model = HandModel::defaultModel();
  std::vector<std::array<ViewCues, 2>> cues;
  std::vector<std::array<cv::Mat, 2>> images;  // undistorted, processing size: the stereo matching's
};

const MovingClip& movingClip() {
  static const MovingClip clip = [] {
    MovingClip c;
    const StereoCamera cam = defaultSyntheticCamera();
    const Renderer renderer(cam, RenderOptions{});
    const TrackerConfig config = defaultTrackerConfig();
    CueExtractor ex[2] = {CueExtractor(cam, kLeft, config.cues), CueExtractor(cam, kRight, config.cues)};
    const auto motion = makeMotion("transitions", c.model, 300, 1);
    for (int i = 0; i <= 60; ++i) {
      const Segments segs = c.model.segments(motion[static_cast<size_t>(i)].state);
      std::array<ViewCues, 2> v;
      std::array<cv::Mat, 2> images;
      for (int k = 0; k < 2; ++k) {
        ex[k].extract(renderer.render(segs, k, i).colour, v[static_cast<size_t>(k)]);
        images[static_cast<size_t>(k)] = ex[k].undistorted().clone();
      }
      c.cues.push_back(v);
      c.images.push_back(images);
    }
    return c;
  }();
  return clip;
}

void BM_TrackerSequence_OpenCl(benchmark::State& state) {
  const MovingClip& clip = movingClip();
  TrackerConfig c = defaultTrackerConfig();
  c.filter.iterationsPerFrame = static_cast<int>(state.range(0));
  c.rating.zbuffer.rowStep = static_cast<int>(state.range(1));
  if (state.range(2) == 0) c.rating.weightDepth = 0.f;
  OpenClBackend b(clip.model, c.rating, benchDevice());
  StereoMatcher matcher(c.cues.stereo);
  state.SetLabel(b.name());
  for (auto _ : state) {
    state.PauseTiming();
    Tracker t(clip.model, c, b);
    t.track(clip.cues[0][0], clip.cues[0][1]);
    state.ResumeTiming();
    for (size_t i = 1; i < clip.cues.size(); ++i) {
      // The depth cue's matching is part of a frame's cost, as in `handtrack track`.
      std::array<ViewCues, 2> v = clip.cues[i];
      if (const auto window = t.depthWindow(v[0].view))
        matcher.match(clip.images[i][0], clip.images[i][1], v[0], v[1], *window);
      benchmark::DoNotOptimize(t.track(v[0], v[1]));
    }
  }
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(clip.cues.size() - 1),
                                                  benchmark::Counter::kIsIterationInvariantRate);
}
// (1, 2, 1): the default config; (1, 2, 0) without the depth cue (rating.weight_depth: 0);
// (2, 1, 1): config/tracker_accurate.yml.
BENCHMARK(BM_TrackerSequence_OpenCl)
    ->ArgNames({"iterations", "step", "depth"})->Args({1, 2, 1})->Args({1, 2, 0})->Args({2, 1, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_CueImages(benchmark::State& state) {
  const Workload& w = workload();
  CueExtractor e(w.camera, kLeft, w.config.cues);
  ViewCues out;
  for (auto _ : state) {
    e.extract(w.frames[0], out);
    benchmark::DoNotOptimize(out.skin.data);
  }
  state.counters["views/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_CueImages)->Unit(benchmark::kMillisecond)->UseRealTime();

// The stereo depth check the tracker runs on each frame's estimate (both views).
void BM_StereoDepthGap(benchmark::State& state) {
  const Workload& w = workload();
  const Segments segs = w.model.segments(w.truth);
  for (auto _ : state) benchmark::DoNotOptimize(stereoDepthGap(segs, w.cues[0], w.cues[1]));
  state.counters["frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_StereoDepthGap)->Unit(benchmark::kMillisecond)->UseRealTime();

// The depth cue's stereo matching of one frame, about the hand (both views' images, the
// left view's depth).
void BM_StereoMatching(benchmark::State& state) {
  const Workload& w = workload();
  CueExtractor ex[2] = {CueExtractor(w.camera, kLeft, w.config.cues), CueExtractor(w.camera, kRight, w.config.cues)};
  ViewCues v[2];
  for (int k = 0; k < 2; ++k) ex[k].extract(w.frames[k], v[k]);
  const auto window = handWindow(w.model.keypoints(w.truth), v[0].view, w.config.cues.stereo);
  StereoMatcher m(w.config.cues.stereo);
  for (auto _ : state) {
    m.match(ex[0].undistorted(), ex[1].undistorted(), v[0], v[1], *window);
    benchmark::DoNotOptimize(v[0].depth.data);
  }
  state.counters["frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_StereoMatching)->Unit(benchmark::kMillisecond)->UseRealTime();

// Rating with the left view's stereo depth (the depth cue's sums too), on the C++ rows
// (all threads) and on OpenCL, row step 2: against BM_Rating_CpuRows/0/2 and
// BM_Rating_OpenCl/8/0/2 without it.
const Workload& workloadWithDepth() {
  static const Workload w = makeWorkload(WorkloadSpec{.stereoDepth = true});
  return w;
}
void rateBatchWithDepth(benchmark::State& state, RatingBackend& backend) {
  const Workload& w = workloadWithDepth();
  std::vector<ParticleRating> out;
  backend.rate(w.particles, w.views(), out);
  for (auto _ : state) {
    backend.rate(w.particles, w.views(), out);
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["stereo_frames/s"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}
void BM_Rating_CpuRows_Depth(benchmark::State& state) {
  ParallelCpuBackend b(workload().model, ratingOnRows(2), 0);
  rateBatchWithDepth(state, b);
}
BENCHMARK(BM_Rating_CpuRows_Depth)->Unit(benchmark::kMillisecond)->UseRealTime();
void BM_Rating_OpenCl_Depth(benchmark::State& state) {
  OpenClOptions o = benchDevice();
  o.workGroupSize = 8;
  OpenClBackend b(workload().model, ratingOnRows(2), o);
  state.SetLabel(b.name());
  rateBatchWithDepth(state, b);
}
BENCHMARK(BM_Rating_OpenCl_Depth)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

// The palm detector on one 720x720 view (the real clip's left frame 60, hand in view), with
// handtrack's 5x5 depthwise convolution (arg 1) and with OpenCV's own (arg 0). The tracker
// runs it on both views while no hand is tracked and every init.palm_check_frames frames.
void BM_PalmDetector(benchmark::State& state) {
  const std::string model = handtrack::defaultPalmModelPath();
  if (model.empty()) {
    state.SkipWithError("no palm model");
    return;
  }
  handtrack::PalmDetectorParams p;
  p.fastDepthwise = state.range(0) != 0;
  handtrack::PalmDetector detector(model, p);
  cv::VideoCapture video(std::string(HANDTRACK_SOURCE_DIR) + "/tests/data/real_webcam_pair/left.mp4");
  cv::Mat frame;
  for (int i = 0; i <= 60; ++i) video.read(frame);
  if (frame.empty()) {
    state.SkipWithError("cannot read tests/data/real_webcam_pair/left.mp4");
    return;
  }
  size_t palms = 0;
  for (auto _ : state) palms += detector.detect(frame).size();
  state.counters["views/s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["palms"] = static_cast<double>(palms) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_PalmDetector)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond)->UseRealTime();

BENCHMARK_MAIN();
