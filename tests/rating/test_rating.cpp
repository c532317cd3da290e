// Rating configuration probability (paper IV.D): eq. 1-5 on hand-made sums, and the
// requirement that on a rendered frame the true state out-rates every single-DOF
// perturbation of it.
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/cues/cue_images.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/filter/refinement.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/camera/stereo_camera.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/filter/tracker_config.hpp"

using namespace handtrack;

namespace {

const cv::Size kProcessing(320, 240);

// The global pose of the `transitions` motion: upright, 45 cm away, turned a little.
HandState standingPose() { return transitionsPose(); }

// Cue images of one rendered view, built without the project's skin detector: Phi^a is
// where the renderer hit the hand, Phi^e the grey-level Sobel magnitude inside the dilated
// mask, scaled to 0..255.
ViewCues cuesFromRendering(const RenderedView& r, const StereoCamera& cam, int view) {
  ViewCues c;
  c.view = cam.pinholeView(view, kProcessing);
  cv::Mat1b full(r.depth.size(), uchar(0));
  for (int y = 0; y < r.depth.rows; ++y)
    for (int x = 0; x < r.depth.cols; ++x)
      if (std::isfinite(r.depth(y, x))) full(y, x) = 1;
  cv::resize(full, c.skin, kProcessing, 0, 0, cv::INTER_NEAREST);
  c.skinPixels = cv::countNonZero(c.skin);

  // The gradient is taken at full resolution and its magnitude then averaged down. Sobel of
  // the downsampled grey image (with or without a 3x3 blur first) smears the faint contour
  // of a curled finger lying inside the hand's silhouette: there the area cue cannot tell
  // the finger's position, only that contour can, and with the smeared one a curled ring
  // or little finger moved by 0.2 rad out-rates the true one (pointing, fist, V sign).
  cv::Mat grey;
  cv::cvtColor(r.colour, grey, cv::COLOR_BGR2GRAY);
  cv::Mat1f gx, gy, fullMag, mag;
  cv::Sobel(grey, gx, CV_32F, 1, 0);
  cv::Sobel(grey, gy, CV_32F, 0, 1);
  cv::magnitude(gx, gy, fullMag);
  cv::resize(fullMag, mag, kProcessing, 0, 0, cv::INTER_AREA);
  cv::Mat1b mask;
  cv::dilate(c.skin, mask, cv::getStructuringElement(cv::MORPH_RECT, {5, 5}));
  double maxMag = 0;
  cv::minMaxLoc(mag, nullptr, &maxMag, nullptr, nullptr, mask);
  cv::Mat1b edge;
  mag.convertTo(edge, CV_8U, maxMag > 0 ? 255.0 / maxMag : 0.0);
  c.edge = cv::Mat1b(kProcessing, uchar(0));
  edge.copyTo(c.edge, mask);
  c.maxIntensity = 255;
  return c;
}

struct Scene {
  HandState truth;
  ViewCues cues[2];
  std::vector<const ViewCues*> views() const { return {&cues[0], &cues[1]}; }
};

// Cue images from the project's own preprocessing (HSV skin mask, mask-cut edge image).
enum class Cues { kFromRendering, kFromExtractor };

Scene renderScene(const HandModel& model, const HandState& truth, Cues cues = Cues::kFromRendering) {
  const StereoCamera cam = defaultSyntheticCamera();
  RenderOptions ro;
  ro.background = Background::kPlain;
  ro.seed = 1;
  const Renderer renderer(cam, ro);
  Scene s;
  s.truth = truth;
  const Segments segs = model.segments(truth);
  for (int v = 0; v < 2; ++v) {
    const RenderedView r = renderer.render(segs, v, 0);
    if (cues == Cues::kFromRendering) {
      s.cues[v] = cuesFromRendering(r, cam, v);
    } else {
      CueParams p;
      p.processing = kProcessing;
      CueExtractor(cam, v, p).extract(r.colour, s.cues[v]);
    }
  }
  return s;
}

// Every single-DOF perturbation of the truth: +-10 mm for the translation, +-0.2 rad for
// the rest, clamped to the joint limits; those that clamping undoes are left out.
struct Perturbation {
  HandState state;
  std::string what;
};

std::vector<Perturbation> perturbations(const HandModel& model, const HandState& truth) {
  std::vector<Perturbation> out;
  for (int i = 0; i < kStateDim; ++i) {
    const double step = i < 3 ? 10.0 : 0.2;
    for (const double sign : {+1.0, -1.0}) {
      HandState s = truth;
      s[i] += sign * step;
      s = model.limits().clamp(s);
      if (std::fabs(s[i] - truth[i]) < 1e-9) continue;
      out.push_back({s, std::string(stateName(i)) + (sign > 0 ? " +" : " -")});
    }
  }
  return out;
}

std::string describe(const ParticleRating& r) {
  std::ostringstream os;
  os << "pi=" << r.pi << " area=" << r.area << " edge=" << r.edge << " coll=" << r.collision;
  for (const CueSums& s : r.views)
    os << " [area " << s.areaPixels << " hits " << s.skinHits << " edgepx " << s.edgePixels
       << " energy " << s.edgeEnergy << "]";
  return os.str();
}

// Rates truth and all its perturbations; expects the truth strictly best.
void expectTruthBest(const HandModel& model, const Scene& scene, const std::string& name) {
  ReferenceBackend backend(model, RatingParams{});
  const std::vector<Perturbation> pert = perturbations(model, scene.truth);
  ASSERT_GE(pert.size(), 20u) << name;
  std::vector<HandState> particles = {scene.truth};
  for (const Perturbation& p : pert) particles.push_back(p.state);
  std::vector<ParticleRating> out;
  backend.rate(particles, scene.views(), out);
  ASSERT_EQ(out.size(), particles.size());
  const ParticleRating& truth = out[0];
  // The truth itself must look like a good fit, or the comparison means little.
  EXPECT_GT(truth.area, 0.8f) << name << ": " << describe(truth);
  EXPECT_EQ(truth.collision, 1.f) << name;
  for (size_t k = 0; k < pert.size(); ++k) {
    EXPECT_LT(out[k + 1].pi, truth.pi)
        << name << ": perturbation " << pert[k].what << " rates at least as high as the truth\n"
        << "  truth: " << describe(truth) << "\n  " << pert[k].what << ": "
        << describe(out[k + 1]);
  }
}

// How many single-DOF perturbations rate at least as high as the truth.
int perturbationsBeatingTruth(const HandModel& model, const Scene& scene) {
  ReferenceBackend backend(model, RatingParams{});
  std::vector<HandState> particles = {scene.truth};
  for (const Perturbation& p : perturbations(model, scene.truth)) particles.push_back(p.state);
  std::vector<ParticleRating> out;
  backend.rate(particles, scene.views(), out);
  int n = 0;
  const std::vector<Perturbation> ps = perturbations(model, scene.truth);
  for (size_t k = 1; k < out.size(); ++k) {
    if (out[k].pi < out[0].pi) continue;
    ++n;
    std::printf("  the truth ties with or loses to %s\n", ps[k - 1].what.c_str());
  }
  return n;
}

// A view whose cue images are blank: the arithmetic tests set the sums by hand.
ViewCues blankCues(int skinPixels, int maxIntensity) {
  ViewCues v;
  v.skin = cv::Mat1b(kProcessing, uchar(0));
  v.edge = cv::Mat1b(kProcessing, uchar(0));
  v.skinPixels = skinPixels;
  v.maxIntensity = maxIntensity;
  return v;
}

CueSums sums(uint32_t area, uint32_t hits, uint32_t edgePixels, uint32_t edgeEnergy) {
  CueSums s;
  s.areaPixels = area;
  s.skinHits = hits;
  s.edgePixels = edgePixels;
  s.edgeEnergy = edgeEnergy;
  return s;
}

HandState shifted(const HandState& s, int dof, double by) {
  HandState out = s;
  out[dof] += by;
  return out;
}

}  // namespace

// ---- eq. 3-5 on hand-made sums ----

TEST(Rating, AreaCueIsFoundMinusMissingOverSkin) {
  const ViewCues v = blankCues(120, 255);
  // mu^a = 80 found, mu^m = 100 - 80 = 20 missing: (80 - 20) / 120.
  EXPECT_FLOAT_EQ(areaCue(sums(100, 80, 0, 0), v), 0.5f);
  // Every covered pixel is skin and the model covers all the skin: 1.
  EXPECT_FLOAT_EQ(areaCue(sums(120, 120, 0, 0), v), 1.0f);
  // More missing than found: clipped to 0, never negative.
  EXPECT_FLOAT_EQ(areaCue(sums(100, 30, 0, 0), v), 0.0f);
  EXPECT_FLOAT_EQ(areaCue(sums(100, 50, 0, 0), v), 0.0f);
  // Nothing covered.
  EXPECT_FLOAT_EQ(areaCue(sums(0, 0, 0, 0), v), 0.0f);
  // A frame without skin rates 0, not a division by zero.
  EXPECT_FLOAT_EQ(areaCue(sums(100, 0, 0, 0), blankCues(0, 255)), 0.0f);
}

TEST(Rating, EdgeCueIsMeanSquaredIntensityOverMaxSquared) {
  const ViewCues v = blankCues(100, 255);
  // Ten edge pixels of intensity 128: 128^2 / 255^2.
  EXPECT_FLOAT_EQ(edgeCue(sums(0, 0, 10, 10 * 128 * 128), v), 128.f * 128.f / (255.f * 255.f));
  // Every edge pixel at MaxIntensity: 1.
  EXPECT_FLOAT_EQ(edgeCue(sums(0, 0, 7, 7 * 255 * 255), v), 1.0f);
  // Normalised by |Pi^e|: half the pixels at 200, half at 0.
  EXPECT_FLOAT_EQ(edgeCue(sums(0, 0, 4, 2 * 200 * 200), v), 0.5f * 200.f * 200.f / (255.f * 255.f));
  // MaxIntensity other than 255.
  EXPECT_FLOAT_EQ(edgeCue(sums(0, 0, 2, 2 * 50 * 50), blankCues(100, 100)), 0.25f);
  // No edge pixel in the model: 0.
  EXPECT_FLOAT_EQ(edgeCue(sums(50, 50, 0, 0), v), 0.0f);
}

TEST(Rating, CombineRatingFollowsEquation5WithNormalisedWeights) {
  const ViewCues a = blankCues(200, 255), b = blankCues(100, 100);
  ParticleRating r;
  // View a: area (150 - 50) / 200 = 0.5, edge 10 * 255^2 / (40 * 255^2) = 0.25.
  // View b: area (65 - 35) / 100 = 0.3, edge 5 * 100^2 / (50 * 100^2) = 0.1.
  r.views = {sums(200, 150, 40, 10 * 255 * 255), sums(100, 65, 50, 5 * 100 * 100)};
  r.collision = 0.8f;
  RatingParams p;
  p.lambda = 5.f;
  p.weightEdge = 2.f;  // not normalised: 2 : 1 : 1 -> 0.5, 0.25, 0.25
  p.weightArea = 1.f;
  p.weightCollision = 1.f;
  combineRating({&a, &b}, p, r);
  EXPECT_NEAR(r.area, 0.4, 1e-6);   // mean over the views
  EXPECT_NEAR(r.edge, 0.175, 1e-6);
  EXPECT_FLOAT_EQ(r.collision, 0.8f);  // untouched
  const double mix = 0.5 * 0.175 + 0.25 * 0.4 + 0.25 * 0.8;
  EXPECT_NEAR(r.pi, std::exp(-5.0 * (1.0 - mix)), 1e-6);

  // Scaling all weights changes nothing: they are normalised.
  ParticleRating r2 = r;
  RatingParams p2 = p;
  p2.weightEdge *= 10.f;
  p2.weightArea *= 10.f;
  p2.weightCollision *= 10.f;
  combineRating({&a, &b}, p2, r2);
  EXPECT_NEAR(r2.pi, r.pi, 1e-6);

  // One view (interleaved rating): that view's cues, not halved.
  ParticleRating one;
  one.views = {sums(200, 150, 40, 10 * 255 * 255)};
  one.collision = 1.f;
  combineRating({&a}, p, one);
  EXPECT_NEAR(one.area, 0.5, 1e-6);
  EXPECT_NEAR(one.edge, 0.25, 1e-6);
  EXPECT_NEAR(one.pi, std::exp(-5.0 * (1.0 - (0.5 * 0.25 + 0.25 * 0.5 + 0.25))), 1e-6);
}

TEST(Rating, PiLiesBetweenExpMinusLambdaAndOne) {
  const ViewCues v = blankCues(100, 255);
  const RatingParams p;  // defaults
  ParticleRating worst;
  worst.views = {sums(100, 10, 20, 0)};
  worst.collision = 0.f;
  combineRating({&v}, p, worst);
  EXPECT_NEAR(worst.pi, std::exp(-p.lambda), 1e-6 * std::exp(-p.lambda));

  ParticleRating best;
  best.views = {sums(100, 100, 20, 20 * 255 * 255)};
  best.collision = 1.f;
  combineRating({&v}, p, best);
  EXPECT_NEAR(best.pi, 1.0, 1e-6);

  // Anything in between stays in range, and pi rises with each cue.
  for (uint32_t hits = 50; hits <= 100; hits += 10) {
    for (uint32_t e = 0; e <= 255; e += 51) {
      for (const float coll : {0.f, 0.5f, 1.f}) {
        ParticleRating r;
        r.views = {sums(100, hits, 10, 10 * e * e)};
        r.collision = coll;
        combineRating({&v}, p, r);
        EXPECT_GE(r.pi, std::exp(-p.lambda) * (1 - 1e-6));
        EXPECT_LE(r.pi, 1.f);
        ParticleRating more = r;
        more.collision = std::min(1.f, coll + 0.25f);
        combineRating({&v}, p, more);
        if (coll < 1.f) {
          EXPECT_GT(more.pi, r.pi);
        }
      }
    }
  }
}

// ---- on rendered frames ----

TEST(Rating, TruthBeatsSingleDofPerturbationsOpenHand) {
  const HandModel model = HandModel::defaultModel();
  expectTruthBest(model, renderScene(model, posture(model, 1, standingPose())), "open hand");
}

TEST(Rating, TruthBeatsSingleDofPerturbationsPointing) {
  const HandModel model = HandModel::defaultModel();
  expectTruthBest(model, renderScene(model, posture(model, 3, standingPose())), "pointing");
}

TEST(Rating, TruthBeatsSingleDofPerturbationsFistAndVSign) {
  const HandModel model = HandModel::defaultModel();
  expectTruthBest(model, renderScene(model, posture(model, 2, standingPose())), "fist");
  expectTruthBest(model, renderScene(model, posture(model, 4, standingPose())), "V sign");
}

TEST(Rating, TruthBeatsSingleDofPerturbationsSweepFrames) {
  const HandModel model = HandModel::defaultModel();
  const std::vector<MotionFrame> sweep = makeMotion("sweep", model, 300, 1);
  for (const int frame : {20, 60, 100, 140, 200, 250}) {
    const HandState& truth = sweep[static_cast<size_t>(frame)].state;
    ASSERT_EQ(collisionCue(model.segments(truth), CollisionParams{}), 1.0) << frame;
    expectTruthBest(model, renderScene(model, truth), "sweep frame " + std::to_string(frame));
  }
}

// Over the whole sweep (every 10th frame, 30 frames, 34 perturbations each) the truth loses
// to a perturbation only where a finger cannot be seen: at frame 170 the hand is turned
// sideways and the curled little finger hides behind the ring finger, so its abduction
// moves no visible pixel; since the sweep moves the thumb, one index abduction and one thumb
// CMC flexion tie the same way (4 of 1020). This bounds such ties, so a rating change that
// makes them common fails here.
TEST(Rating, SweepTruthRarelyTiesWithAPerturbation) {
  const HandModel model = HandModel::defaultModel();
  const std::vector<MotionFrame> sweep = makeMotion("sweep", model, 300, 1);
  int beaten = 0, total = 0;
  for (int frame = 0; frame < 300; frame += 10) {
    beaten += perturbationsBeatingTruth(model, renderScene(model, sweep[static_cast<size_t>(frame)].state));
    total += 2 * kStateDim;
  }
  EXPECT_LE(beaten, 4) << "of " << total << " perturbations";
}

// The same requirement through the real preprocessing, so the cue images the tracker sees
// keep the truth on top too.
TEST(Rating, TruthBeatsSingleDofPerturbationsWithCueExtractor) {
  const HandModel model = HandModel::defaultModel();
  for (int p = 1; p <= kNumPostures; ++p)
    expectTruthBest(model, renderScene(model, posture(model, p, standingPose()), Cues::kFromExtractor),
                    "posture " + std::to_string(p) + " (CueExtractor)");
}

TEST(Rating, ParticleOffTheHandRatesLower) {
  const HandModel model = HandModel::defaultModel();
  const Scene scene = renderScene(model, posture(model, 1, standingPose()));
  ReferenceBackend backend(model, RatingParams{});
  const std::vector<HandState> particles = {
      scene.truth, shifted(scene.truth, kTx, 150), shifted(scene.truth, kTy, -160),
      shifted(scene.truth, kTz, 300), shifted(scene.truth, kRz, 1.5)};
  std::vector<ParticleRating> out;
  backend.rate(particles, scene.views(), out);
  ASSERT_EQ(out.size(), particles.size());
  for (size_t k = 1; k < out.size(); ++k) {
    EXPECT_LT(out[k].pi, out[0].pi) << k;
    EXPECT_LT(out[k].area, 0.5f * out[0].area) << k;
  }
  // 15 cm to the side the model covers no skin at all.
  EXPECT_EQ(out[1].views[0].skinHits, 0u);
  EXPECT_EQ(out[1].views[1].skinHits, 0u);
  EXPECT_FLOAT_EQ(out[1].area, 0.f);
}

TEST(Rating, RateMatchesItsParts) {
  const HandModel model = HandModel::defaultModel();
  const Scene scene = renderScene(model, posture(model, 4, standingPose()));
  const RatingParams params;
  ReferenceBackend backend(model, params);
  const HandState other = shifted(shifted(scene.truth, kIndexAbd, -0.3), kMiddleAbd, 0.3);
  std::vector<ParticleRating> out;
  backend.rate({scene.truth, other}, scene.views(), out);
  ASSERT_EQ(out.size(), 2u);
  for (size_t n = 0; n < 2; ++n) {
    const Segments segs = model.segments(n == 0 ? scene.truth : other);
    ASSERT_EQ(out[n].views.size(), 2u);
    ParticleRating expect;
    for (int v = 0; v < 2; ++v) {
      ZBuffer zb;
      expect.views.push_back(backend.rateView(segs, scene.cues[v], zb));
      EXPECT_EQ(out[n].views[static_cast<size_t>(v)], expect.views.back()) << n << " view " << v;
      EXPECT_GT(expect.views.back().areaPixels, 1000u);
      EXPECT_GT(expect.views.back().edgePixels, 200u);
    }
    expect.collision = static_cast<float>(collisionCue(segs, params.collision));
    EXPECT_FLOAT_EQ(out[n].collision, expect.collision) << n;
    combineRating(scene.views(), params, expect);
    EXPECT_FLOAT_EQ(out[n].area, expect.area) << n;
    EXPECT_FLOAT_EQ(out[n].edge, expect.edge) << n;
    EXPECT_FLOAT_EQ(out[n].pi, expect.pi) << n;
  }
  // The second particle's fingers collide, and that is what pi^coll sees.
  EXPECT_LT(out[1].collision, 1.f);
  EXPECT_EQ(out[0].collision, 1.f);

  // Rating one view only gives that view's sums.
  std::vector<ParticleRating> left;
  backend.rate({scene.truth}, {&scene.cues[0]}, left);
  ASSERT_EQ(left.size(), 1u);
  ASSERT_EQ(left[0].views.size(), 1u);
  EXPECT_EQ(left[0].views[0], out[0].views[0]);
}

TEST(Rating, IsDeterministic) {
  const HandModel model = HandModel::defaultModel();
  const std::vector<MotionFrame> sweep = makeMotion("sweep", model, 300, 1);
  const Scene scene = renderScene(model, sweep[60].state);
  std::vector<HandState> particles;
  for (int k = 0; k < 12; ++k) particles.push_back(sweep[static_cast<size_t>(40 + 3 * k)].state);
  ReferenceBackend b1(model, RatingParams{}), b2(model, RatingParams{});
  std::vector<ParticleRating> r1, r2, r3;
  b1.rate(particles, scene.views(), r1);
  b1.rate(particles, scene.views(), r2);  // same backend, scratch reused
  std::vector<HandState> reversed(particles.rbegin(), particles.rend());
  b2.rate(reversed, scene.views(), r3);   // order must not matter
  ASSERT_EQ(r1.size(), particles.size());
  ASSERT_EQ(r3.size(), particles.size());
  for (size_t n = 0; n < particles.size(); ++n) {
    const ParticleRating& c = r3[particles.size() - 1 - n];
    EXPECT_EQ(r1[n].views, r2[n].views);
    EXPECT_EQ(r1[n].views, c.views);
    EXPECT_EQ(r1[n].pi, r2[n].pi);
    EXPECT_EQ(r1[n].pi, c.pi);
    EXPECT_EQ(r1[n].collision, c.collision);
  }
  // The same scene rendered again gives the same cue images.
  const Scene again = renderScene(model, sweep[60].state);
  for (int v = 0; v < 2; ++v) {
    EXPECT_EQ(cv::countNonZero(again.cues[v].skin != scene.cues[v].skin), 0);
    EXPECT_EQ(cv::countNonZero(again.cues[v].edge != scene.cues[v].edge), 0);
  }
}

// Refinement (refinement.hpp): from a state a few diffusion steps off the truth, the pattern
// search on the likelihood moves towards the truth, never to a lower rating.
namespace {
double meanKeypointError(const HandModel& model, const HandState& a, const HandState& b) {
  const Keypoints ka = model.keypoints(a), kb = model.keypoints(b);
  double sum = 0;
  for (size_t k = 0; k < ka.size(); ++k) sum += (ka[k] - kb[k]).norm();
  return sum / static_cast<double>(ka.size());
}
}  // namespace

TEST(Refinement, ClimbsFromAnOffEstimateTowardsTheTruth) {
  const HandModel model = HandModel::defaultModel();
  const HandState sigma = defaultTrackerConfig().filter.sigma;
  for (const int p : {1, 3}) {
    const Scene scene = renderScene(model, posture(model, p, standingPose()));
    // Off by one to two sigmas in the hand's place, turn and several fingers at once.
    HandState start = scene.truth;
    start[0] += 1.5 * sigma[0];
    start[2] -= 1.0 * sigma[2];
    start[4] += 1.0 * sigma[4];
    start[6] += 1.5 * sigma[6];
    start[9] -= 1.0 * sigma[9];
    start[14] += 1.0 * sigma[14];
    start = model.limits().clamp(start);
    ReferenceBackend backend(model, RatingParams{});
    std::vector<ParticleRating> r;
    backend.rate({start}, scene.views(), r);
    const RefinedEstimate refined = refineEstimate(start, sigma, 5, model.limits(), backend, scene.views());
    const double before = meanKeypointError(model, start, scene.truth);
    const double after = meanKeypointError(model, refined.state, scene.truth);
    SCOPED_TRACE("posture " + std::to_string(p));
    EXPECT_GT(refined.mix, r[0].mix);
    EXPECT_LT(after, 0.6 * before) << "before " << before << " mm, after " << after << " mm";
    EXPECT_GT(refined.ratings, 5 * 2 * kStateDim / 2);
  }
}

TEST(Refinement, KeepsAStartNoStepImprovesAndTheDofsItIsNotGiven) {
  const HandModel model = HandModel::defaultModel();
  const Scene scene = renderScene(model, posture(model, 1, standingPose()));
  ReferenceBackend backend(model, RatingParams{});
  // No rounds: the start, rated once.
  const RefinedEstimate none = refineEstimate(scene.truth, defaultTrackerConfig().filter.sigma, 0,
                                              model.limits(), backend, scene.views());
  EXPECT_EQ(none.state, model.limits().clamp(scene.truth));
  EXPECT_EQ(none.ratings, 1);
  // Only the index MCP searched: every other DOF stays where it started.
  HandState start = scene.truth;
  start[6] += 0.3;
  start[0] += 8.0;
  start = model.limits().clamp(start);
  HandState step = HandState::Zero();
  step[6] = 0.1;
  const RefinedEstimate one = refineEstimate(start, step, 6, model.limits(), backend, scene.views());
  for (int d = 0; d < kStateDim; ++d)
    if (d != 6) {
      EXPECT_EQ(one.state[d], start[d]) << stateName(d);
    }
  EXPECT_LT(std::fabs(one.state[6] - scene.truth[6]), 0.3);
  // The same input, the same result.
  const RefinedEstimate again = refineEstimate(start, step, 6, model.limits(), backend, scene.views());
  EXPECT_EQ(again.state, one.state);
  EXPECT_EQ(again.mix, one.mix);
}
