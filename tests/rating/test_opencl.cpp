// The fast backends against the C++ reference: the same integer cue sums for every
// (particle, view), the same collision cue and pi to 1e-4 relative, and the same tracker
// estimates. Checked for the CPU row backend and for both OpenCL kernel set-ups (whole views
// per work-item, the CPU default; bands of rows, the GPU default) on whatever OpenCL device
// HANDTRACK_TEST_DEVICE names (PoCL by default).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <thread>

#include "handtrack/rating/opencl_backend.hpp"
#include "handtrack/rating/parallel_backend.hpp"
#include "handtrack/filter/particle_set.hpp"
#include "handtrack/filter/tracker.hpp"
#include "handtrack/rating/warm_start_backend.hpp"
#include "handtrack/synth/workload.hpp"

using namespace handtrack;

namespace {

OpenClOptions testOptions() {
  OpenClOptions o;
  const char* d = std::getenv("HANDTRACK_TEST_DEVICE");
  o.device = d ? d : "";
  o.verbose = false;
  return o;
}

// The backends every batch is checked on, by name.
std::vector<std::pair<std::string, std::unique_ptr<RatingBackend>>> fastBackends(
    const HandModel& model, const RatingParams& rating) {
  std::vector<std::pair<std::string, std::unique_ptr<RatingBackend>>> out;
  out.emplace_back("cpu rows", std::make_unique<ParallelCpuBackend>(model, rating, 2));
  out.emplace_back("opencl", std::make_unique<OpenClBackend>(model, rating, testOptions()));
  OpenClOptions banded = testOptions();
  banded.bandRows = 8;
  banded.workGroupSize = 16;
  out.emplace_back("opencl bands of 8 rows", std::make_unique<OpenClBackend>(model, rating, banded));
  return out;
}

void expectSameRatings(const Workload& w, const HandModel& model, const std::vector<HandState>& ps,
                       int minCoveredViews = -1, const std::vector<double>& sizes = {}) {
  ReferenceBackend ref(model, w.config.rating);
  std::vector<ParticleRating> a;
  ref.rate(ps, w.views(), a, sizes);
  int covered = 0;
  for (const ParticleRating& r : a)
    for (const CueSums& v : r.views) covered += v.areaPixels > 0 ? 1 : 0;
  // The batch really drew something (by default: on average more than one view a particle).
  EXPECT_GE(covered, minCoveredViews >= 0 ? minCoveredViews : static_cast<int>(a.size()));
  for (auto& [name, backend] : fastBackends(model, w.config.rating)) {
    std::vector<ParticleRating> b;
    backend->rate(ps, w.views(), b, sizes);
    ASSERT_EQ(a.size(), b.size()) << name;
    int wrong = 0;
    for (size_t n = 0; n < a.size(); ++n) {
      for (size_t v = 0; v < 2; ++v) {
        if (a[n].views[v] == b[n].views[v] || ++wrong > 5) continue;
        ADD_FAILURE() << name << ", particle " << n << " view " << v << ": reference area "
                      << a[n].views[v].areaPixels << " hits " << a[n].views[v].skinHits << " edges "
                      << a[n].views[v].edgePixels << " energy " << a[n].views[v].edgeEnergy << ", got "
                      << b[n].views[v].areaPixels << " " << b[n].views[v].skinHits << " "
                      << b[n].views[v].edgePixels << " " << b[n].views[v].edgeEnergy << "; depth pixels "
                      << a[n].views[v].depthPixels << " residual " << a[n].views[v].depthResidual << ", got "
                      << b[n].views[v].depthPixels << " " << b[n].views[v].depthResidual;
      }
      EXPECT_NEAR(a[n].collision, b[n].collision, 1e-4 * std::max(1.f, a[n].collision)) << name << " " << n;
      EXPECT_NEAR(a[n].pi, b[n].pi, 1e-4 * a[n].pi + 1e-30) << name << " " << n;
    }
    EXPECT_EQ(wrong, 0) << name;
  }
}

}  // namespace

TEST(OpenCl, ListsDevices) {
  const auto devices = listOpenClDevices();
  ASSERT_FALSE(devices.empty());
  EXPECT_FALSE(devices[0].deviceName.empty());
  EXPECT_GT(devices[0].computeUnits, 0u);
}

TEST(OpenCl, UnknownDeviceIsNamed) {
  try {
    chooseOpenClDevice("no-such-device-xyz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no-such-device-xyz"), std::string::npos) << e.what();
  }
}

TEST(OpenCl, SameSumsAsReferenceForRandomBatches) {
  WorkloadSpec spec;
  spec.particles = 400;
  spec.spread = 3.0;  // wide: many particles cross the image border or each other
  const Workload w = makeWorkload(spec);
  expectSameRatings(w, w.model, w.particles);
}

// The tracked thumb's collision cue (its phalanges against the palm and the fingers): the
// same on the device as in the reference, term by term, with many particles colliding; a
// fixed thumb adds nothing.
TEST(OpenCl, SameCollisionCueWithTheThumbPushedIntoTheHand) {
  WorkloadSpec spec;
  spec.particles = 300;
  spec.seed = 11;
  Workload w = makeWorkload(spec);
  std::mt19937_64 rng(9);
  const JointLimits& lim = w.model.limits();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (HandState& s : w.particles) {  // the thumb flexed far across the palm
    s[kThumbCmcFlex] = lim.lo[kThumbCmcFlex] + (0.5 + 0.5 * u(rng)) * (lim.hi[kThumbCmcFlex] - lim.lo[kThumbCmcFlex]);
    s[kThumbMcpFlex] = lim.lo[kThumbMcpFlex] + (0.5 + 0.5 * u(rng)) * (lim.hi[kThumbMcpFlex] - lim.lo[kThumbMcpFlex]);
  }
  expectSameRatings(w, w.model, w.particles);
  ReferenceBackend ref(w.model, w.config.rating), fixedRef(w.model.withThumbTracked(false), w.config.rating);
  std::vector<ParticleRating> tracked, fixed;
  ref.rate(w.particles, w.views(), tracked);
  std::vector<HandState> atRest = w.particles;
  for (HandState& s : atRest) s = w.model.withThumbTracked(false).limits().clamp(s);
  fixedRef.rate(atRest, w.views(), fixed);
  int colliding = 0;
  for (size_t n = 0; n < tracked.size(); ++n) {
    colliding += tracked[n].collision < fixed[n].collision ? 1 : 0;
    EXPECT_LE(tracked[n].collision, fixed[n].collision) << n;
  }
  EXPECT_GT(colliding, 30) << "too few particles push the thumb into the hand to test it";
}

// The fitted hand size (a factor per particle, about the wrist): every backend rates the
// reference's sums, and a particle of size s is the model scaled by s.
TEST(OpenCl, SameSumsForPerParticleHandSizes) {
  WorkloadSpec spec;
  spec.particles = 300;
  spec.spread = 2.0;
  spec.seed = 31;
  const Workload w = makeWorkload(spec);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.75, 1.3);
  std::vector<double> sizes(w.particles.size());
  for (double& s : sizes) s = u(rng);
  expectSameRatings(w, w.model, w.particles, -1, sizes);

  ReferenceBackend ref(w.model, w.config.rating);
  std::vector<ParticleRating> sized, scaled, plain;
  ref.rate(w.particles, w.views(), sized, sizes);
  ref.rate(w.particles, w.views(), plain);
  int differ = 0;
  for (size_t n = 0; n < w.particles.size(); n += 37) {
    ReferenceBackend one(w.model.withScale(w.model.geometry().scale * sizes[n]), w.config.rating);
    one.rate({w.particles[n]}, w.views(), scaled);
    for (size_t v = 0; v < 2; ++v) EXPECT_EQ(sized[n].views[v], scaled[0].views[v]) << "particle " << n;
    differ += sized[n].views[0] == plain[n].views[0] ? 0 : 1;
  }
  EXPECT_GE(differ, 5);  // the sizes changed what was drawn
  std::vector<ParticleRating> out;
  EXPECT_THROW(ref.rate(w.particles, w.views(), out, std::vector<double>(3, 1.0)), Error);
}

// The shape fit sets another hand model on the tracker's backend (RatingBackend::setModel):
// every backend then rates as a reference made with that model.
TEST(OpenClBackend, RatesWithAModelSetLater) {
  WorkloadSpec spec;
  spec.particles = 300;
  spec.spread = 2.0;
  spec.seed = 9;
  const Workload w = makeWorkload(spec);
  const HandModel other = w.model.withShape({0.9, 1.1, 1.05, 0.95});
  ReferenceBackend truth(other, w.config.rating);
  std::vector<ParticleRating> a, before;
  truth.rate(w.particles, w.views(), a);
  ReferenceBackend oldModel(w.model, w.config.rating);
  oldModel.rate(w.particles, w.views(), before);
  int changed = 0;
  for (size_t n = 0; n < a.size(); ++n) changed += a[n].views[0] == before[n].views[0] ? 0 : 1;
  EXPECT_GE(changed, 100) << "the other shape should change what is drawn";
  auto backends = fastBackends(w.model, w.config.rating);
  backends.emplace_back("reference", std::make_unique<ReferenceBackend>(w.model, w.config.rating));
  for (auto& entry : backends) {
    const std::string& name = entry.first;
    RatingBackend& b = *entry.second;
    std::vector<ParticleRating> r;
    b.rate(w.particles, w.views(), r);  // with the first model (outlines kept on a device)
    b.setModel(other);
    b.rate(w.particles, w.views(), r);
    int wrong = 0;
    for (size_t n = 0; n < a.size(); ++n)
      for (size_t v = 0; v < 2; ++v) wrong += a[n].views[v] == r[n].views[v] ? 0 : 1;
    EXPECT_EQ(wrong, 0) << name;
  }
}

// The warm start rates on the C++ rows until the device is ready, then on the device, with
// the same sums throughout; a device that cannot be made is said once and the C++ rows go on.
TEST(OpenCl, WarmStartRatesAsTheDeviceDoesBeforeAndAfterItIsReady) {
  WorkloadSpec spec;
  spec.particles = 120;
  spec.spread = 2.0;
  const Workload w = makeWorkload(spec);
  ReferenceBackend ref(w.model, w.config.rating);
  std::vector<ParticleRating> expected, got;
  ref.rate(w.particles, w.views(), expected);
  auto same = [&](const std::vector<ParticleRating>& r, const std::string& when) {
    ASSERT_EQ(r.size(), expected.size()) << when;
    for (size_t n = 0; n < r.size(); ++n)
      for (size_t v = 0; v < 2; ++v) ASSERT_EQ(r[n].views[v], expected[n].views[v]) << when << ", particle " << n;
  };
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  const HandModel model = w.model;
  const RatingParams params = w.config.rating;
  std::vector<std::string> failures;
  WarmStartBackend warm(model, params, [=] {
    released.wait();  // the device is "starting" until the test lets it be ready
    return std::unique_ptr<RatingBackend>(std::make_unique<OpenClBackend>(model, params, testOptions()));
  }, [&](const std::string& why) { failures.push_back(why); });
  warm.rate(w.particles, w.views(), got);
  same(got, "before the device was ready");
  EXPECT_FALSE(warm.onDevice());
  EXPECT_EQ(warm.callsBeforeDevice(), 1);
  release.set_value();
  warm.waitForDevice();
  ASSERT_TRUE(warm.onDevice());
  warm.rate(w.particles, w.views(), got);
  same(got, "on the device");
  EXPECT_NE(warm.name().find("opencl"), std::string::npos) << warm.name();
  EXPECT_NE(warm.name().find("first 1 rating calls"), std::string::npos) << warm.name();
  EXPECT_TRUE(failures.empty());

  WarmStartBackend broken(model, params, []() -> std::unique_ptr<RatingBackend> {
    throw Error("OpenCL device 'test' failed to build the kernels");
  }, [&](const std::string& why) { failures.push_back(why); });
  broken.waitForDevice();
  broken.rate(w.particles, w.views(), got);
  same(got, "after the device failed");
  EXPECT_FALSE(broken.onDevice());
  ASSERT_EQ(failures.size(), 1u);
  EXPECT_NE(failures[0].find("failed to build"), std::string::npos);
}

TEST(OpenCl, SameSumsOnRowLattices) {
  // Every second and every fourth row rated: still the reference's sums exactly, on every
  // fast backend (bands of 8 rows hold 4 or 2 lattice rows each).
  for (int step : {2, 4}) {
    WorkloadSpec spec;
    spec.particles = 200;
    spec.spread = 2.0;
    spec.seed = static_cast<uint64_t>(10 + step);
    Workload w = makeWorkload(spec);
    w.config.rating.zbuffer.rowStep = step;
    SCOPED_TRACE("row step " + std::to_string(step));
    expectSameRatings(w, w.model, w.particles);
  }
}

// The depth cue's sums too, exactly: the stereo depth of the left view, and in the right a
// made-up depth field with holes, whose residuals run past the cap in places.
TEST(OpenCl, SameSumsWithAMeasuredDepth) {
  // The OpenCL device set up before the first stereo match: where PoCL was first loaded after
  // SGBM had run, LeakSanitizer's scan of the threads' dynamic TLS at exit read a stale range
  // and crashed (its tracer in ScanRangeForPointers, this test run alone; not a leak).
  const auto devices = fastBackends(HandModel::defaultModel(), defaultTrackerConfig().rating);
  ASSERT_FALSE(devices.empty());
  for (int step : {1, 2}) {
    WorkloadSpec spec;
    spec.particles = 300;
    spec.spread = 2.0;
    spec.seed = static_cast<uint64_t>(20 + step);
    spec.stereoDepth = true;
    Workload w = makeWorkload(spec);
    w.config.rating.zbuffer.rowStep = step;
    ViewCues& r = w.cues[1];
    r.depth.create(r.skin.size());
    r.depth.setTo(std::numeric_limits<float>::quiet_NaN());
    for (int y = 0; y < r.depth.rows; ++y)
      for (int x = 0; x < r.depth.cols; ++x)
        if (r.skin(y, x) && (x + 2 * y) % 5 != 0) r.depth(y, x) = static_cast<float>(440 + 25 * std::sin(x / 9.0) + 0.2 * y);
    ReferenceBackend ref(w.model, w.config.rating);
    std::vector<ParticleRating> a;
    ref.rate(w.particles, w.views(), a);
    int withDepth[2] = {0, 0};
    for (const ParticleRating& p : a)
      for (int v = 0; v < 2; ++v) withDepth[v] += p.views[static_cast<size_t>(v)].depthPixels > 0 ? 1 : 0;
    EXPECT_GT(withDepth[0], 100);
    EXPECT_GT(withDepth[1], 100);
    SCOPED_TRACE("row step " + std::to_string(step));
    expectSameRatings(w, w.model, w.particles);
  }
}

TEST(OpenCl, RowMasksSizedToTheImage) {
  // Built for 320-pixel rows (5 words a mask instead of 16): the same sums as the
  // reference; a wider image is refused, naming both widths.
  WorkloadSpec spec;
  spec.particles = 150;
  spec.spread = 2.0;
  const Workload w = makeWorkload(spec);
  ASSERT_EQ(w.cues[0].skin.cols, 320);
  OpenClOptions o = testOptions();
  o.maxImageWidth = 320;
  OpenClBackend narrow(w.model, w.config.rating, o);
  ReferenceBackend ref(w.model, w.config.rating);
  std::vector<ParticleRating> a, b;
  ref.rate(w.particles, w.views(), a);
  narrow.rate(w.particles, w.views(), b);
  ASSERT_EQ(a.size(), b.size());
  for (size_t n = 0; n < a.size(); ++n)
    for (size_t v = 0; v < 2; ++v) ASSERT_TRUE(a[n].views[v] == b[n].views[v]) << n << " " << v;

  o.maxImageWidth = 200;  // 4 words: 256 pixels
  OpenClBackend tooNarrow(w.model, w.config.rating, o);
  try {
    tooNarrow.rate(w.particles, w.views(), b);
    ADD_FAILURE() << "a 320-pixel image was rated by a backend built for 256";
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("256"), std::string::npos) << msg;
    EXPECT_NE(msg.find("320"), std::string::npos) << msg;
  }
  o.maxImageWidth = 2000;
  EXPECT_THROW(OpenClBackend(w.model, w.config.rating, o), Error);
}

TEST(OpenCl, SameSumsForEveryPostureClutterAndALeftHand) {
  for (int posture = 2; posture <= 5; ++posture) {
    WorkloadSpec spec;
    spec.particles = 120;
    spec.posture = posture;
    spec.background = Background::kClutter;
    spec.noiseSigma = 3;
    spec.seed = static_cast<uint64_t>(posture);
    const Workload w = makeWorkload(spec);
    expectSameRatings(w, w.model, w.particles);
  }
  const Workload w = makeWorkload(WorkloadSpec{});
  const HandModel left = w.model.withSide(HandSide::kLeft).withScale(1.08);
  std::vector<HandState> ps(w.particles.begin(), w.particles.begin() + 150);
  expectSameRatings(w, left, ps);
}

TEST(OpenCl, ParticlesOffTheImageOrBehindTheCamera) {
  const Workload w = makeWorkload(WorkloadSpec{});
  std::vector<HandState> ps;
  for (double tx : {-400.0, -150.0, 0.0, 200.0, 400.0})
    for (double tz : {-100.0, 5.0, 150.0, 900.0}) {
      HandState s = w.truth;
      s[kTx] = tx;
      s[kTz] = tz;
      ps.push_back(s);
    }
  expectSameRatings(w, w.model, ps, 8);  // most of these are meant to miss the image
}

TEST(OpenCl, OneViewAlone) {
  WorkloadSpec spec;
  spec.particles = 100;
  const Workload w = makeWorkload(spec);
  ReferenceBackend ref(w.model, w.config.rating);
  std::vector<ParticleRating> a;
  ref.rate(w.particles, {&w.cues[1]}, a);
  for (auto& [name, backend] : fastBackends(w.model, w.config.rating)) {
    std::vector<ParticleRating> b;
    backend->rate(w.particles, {&w.cues[1]}, b);
    for (size_t n = 0; n < a.size(); ++n) EXPECT_EQ(a[n].views[0], b[n].views[0]) << name << " " << n;
  }
}

// A batch rated pair by pair, as the tracker's second-view cascade does: every particle in
// one view, then a chosen few on the same particles in the other (a device backend then
// rates from the outlines it already holds), then a new batch, which must not be rated from
// the old outlines. Each backend, and the default of RatingBackend, gives the sums of the
// listed pairs exactly as rating every view does, and zero for the rest.
TEST(OpenCl, RatesListedPairsAsAWholeBatchDoes) {
  WorkloadSpec spec;
  spec.particles = 120;
  spec.spread = 2.0;
  const Workload w = makeWorkload(spec);
  ReferenceBackend ref(w.model, w.config.rating);
  std::vector<HandState> other = w.particles;
  for (HandState& s : other) s[kTx] += 4.0;
  std::vector<ParticleRating> whole, wholeOther;
  ref.rate(w.particles, w.views(), whole);
  ref.rate(other, w.views(), wholeOther);
  std::vector<uint32_t> firstView, fewInSecond;
  for (uint32_t i = 0; i < w.particles.size(); ++i) {
    firstView.push_back(2 * i + 1);  // the right view first, as on odd iterations
    if (i % 3 == 0) fewInSecond.push_back(2 * i);
  }
  // Only rate(): the default ratePairs, through it.
  class RateOnly : public RatingBackend {
   public:
    explicit RateOnly(ReferenceBackend& r) : r_(r) {}
    std::string name() const override { return "rate() only"; }
    void rate(const std::vector<HandState>& p, const std::vector<const ViewCues*>& v,
              std::vector<ParticleRating>& out, const std::vector<double>& sizes = {}) override {
      r_.rate(p, v, out, sizes);
    }
    void setModel(const HandModel& m) override { r_.setModel(m); }
   private:
    ReferenceBackend& r_;
  };
  auto backends = fastBackends(w.model, w.config.rating);
  backends.emplace_back("reference", std::make_unique<ReferenceBackend>(w.model, w.config.rating));
  backends.emplace_back("default", std::make_unique<RateOnly>(ref));
  int pairsSeen = 0;
  for (auto& entry : backends) {
    // Named, not a structured binding: clang 14 cannot capture bindings in the lambda.
    const std::string& name = entry.first;
    auto& backend = entry.second;
    const auto check = [&](const std::vector<HandState>& ps, const std::vector<uint32_t>& pairs,
                           const std::vector<ParticleRating>& truth, const std::string& call) {
      std::vector<ParticleRating> got;
      backend->ratePairs(ps, w.views(), pairs, got);
      ASSERT_EQ(got.size(), ps.size()) << name << " " << call;
      const std::vector<uint32_t> listed = listedViews(ps.size(), 2, pairs);
      for (size_t n = 0; n < ps.size(); ++n) {
        for (size_t v = 0; v < 2; ++v) {
          const bool on = (listed[n] >> v) & 1u;
          EXPECT_EQ(got[n].views[v], on ? truth[n].views[v] : CueSums{}) << name << " " << call << " " << n << " " << v;
          pairsSeen += on && truth[n].views[v].areaPixels > 0 ? 1 : 0;
        }
        if (listed[n] != 0u) {
          EXPECT_NEAR(got[n].collision, truth[n].collision, 1e-4) << name << " " << n;
        }
      }
    };
    check(w.particles, firstView, whole, "first view");
    check(w.particles, fewInSecond, whole, "second view, same particles");
    check(other, fewInSecond, wholeOther, "new particles");
  }
  EXPECT_GT(pairsSeen, 6 * 120);  // the batches drew something
  // A pair beyond the batch is refused, naming it.
  try {
    std::vector<ParticleRating> out;
    ref.ratePairs(w.particles, w.views(), {240}, out);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pair 240"), std::string::npos) << e.what();
  }
}

// Rating every particle in both views, and the second-view cascade, which rates fewer pairs
// the same way: with the same seed, the reference and OpenCL trackers agree.
TEST(OpenCl, TrackerGivesTheSameEstimatesOnBothBackends) {
  WorkloadSpec spec;
  spec.particles = 300;
  const Workload w = makeWorkload(spec);
  for (const double share : {1.0, 0.5}) {
    SCOPED_TRACE("second-view share " + std::to_string(share));
    TrackerConfig c = w.config;
    c.filter.particles = 300;
    c.filter.secondViewShare = share;
    c.init.secondViewShare = share;
    c.init.iterations = 6;
    ReferenceBackend ref(w.model, c.rating);
    OpenClBackend ocl(w.model, c.rating, testOptions());
    Tracker a(w.model, c, ref), b(w.model, c, ocl);
    for (int frame = 0; frame < 4; ++frame) {
      const TrackResult ra = a.track(w.cues[0], w.cues[1]);
      const TrackResult rb = b.track(w.cues[0], w.cues[1]);
      // Identical sums, so identical weights up to the last bits of pi: the estimates agree
      // to far below a millimetre or a milliradian.
      EXPECT_LT((ra.estimate - rb.estimate).cwiseAbs().maxCoeff(), 1e-6) << "frame " << frame;
    }
  }
}

TEST(OpenCl, KernelThatFailsToBuildShowsTheLog) {
  const auto dir = std::filesystem::temp_directory_path() / "handtrack_broken_kernels";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "fk_project.cl") << "__kernel void fk_project(__global float* x) { x[0] = nonsense; }\n";
  std::ofstream(dir / "rate_rows.cl") << "\n";
  std::ofstream(dir / "z_buffer_rows.h") << "\n";
  OpenClOptions o = testOptions();
  o.kernelDir = dir.string();
  const Workload w = makeWorkload(WorkloadSpec{1, 1});
  try {
    OpenClBackend b(w.model, w.config.rating, o);
    FAIL() << "a broken kernel must not build";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("failed to build the kernels"), std::string::npos) << m;
    EXPECT_NE(m.find("nonsense"), std::string::npos) << "the build log should name the error: " << m;
  }
}

TEST(OpenCl, SameSumsWhenThePixelBudgetChangesTheImageSize) {
  // One backend (as in a tracking run) rates frames of 320x240, 140x105 and 320x240 again,
  // whole views and bands: the sums follow each size and equal the reference's.
  const HandModel model = HandModel::defaultModel();
  OpenClOptions banded = testOptions();
  banded.bandRows = 8;
  const RatingParams rating = defaultTrackerConfig().rating;
  OpenClBackend whole(model, rating, testOptions()), bands(model, rating, banded);
  ReferenceBackend ref(model, rating);
  for (const cv::Size size : {cv::Size(320, 240), cv::Size(140, 105), cv::Size(320, 240)}) {
    WorkloadSpec spec;
    spec.particles = 120;
    spec.depthMm = 300;
    spec.processing = size;
    const Workload w = makeWorkload(spec);
    std::vector<ParticleRating> a, b, c;
    ref.rate(w.particles, w.views(), a);
    whole.rate(w.particles, w.views(), b);
    bands.rate(w.particles, w.views(), c);
    int drawn = 0;
    for (size_t n = 0; n < a.size(); ++n)
      for (size_t v = 0; v < 2; ++v) {
        drawn += a[n].views[v].areaPixels > 0 ? 1 : 0;
        ASSERT_TRUE(a[n].views[v] == b[n].views[v]) << size << " particle " << n << " view " << v;
        ASSERT_TRUE(a[n].views[v] == c[n].views[v]) << size << " bands, particle " << n << " view " << v;
      }
    EXPECT_GT(drawn, 200) << size;
  }
}
