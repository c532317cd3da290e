// The depth cue: the model's surface depth at a pixel, the stereo depth of the skin, and how
// the cue enters eq. 5 beside the paper's three.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <iostream>
#include <opencv2/core.hpp>
#include <string>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/cues/stereo_matching.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/synth/workload.hpp"
#include "handtrack/rating/z_buffer.hpp"

using namespace handtrack;

namespace {

// A cone seen side-on, 40 pixels long and 10 wide in radius, its axis 500 mm away, 10 mm
// in radius.
ProjectedSegment sideOnCone() {
  ProjectedSegment s;
  s.shape = makeRoundCone2D(100.f, 100.f, 10.f, 140.f, 100.f, 10.f);
  s.za = s.zb = 500.f;
  s.ra = s.rb = 10.f;
  s.inFront = true;
  return s;
}

// The mean capped depth residual (mm) of a pose's visible pixels, and how many pixels had a
// measured depth.
std::pair<double, uint32_t> residualOf(const Workload& w, const HandState& pose) {
  ReferenceBackend ref(w.model, w.config.rating);
  ZBuffer z;
  const CueSums s = ref.rateView(w.model.segments(pose), w.cues[0], z);
  return {s.depthPixels ? 0.1 * s.depthResidual / s.depthPixels : 0.0, s.depthPixels};
}

}  // namespace

TEST(DepthCue, SurfaceDepthIsTheConesFront) {
  const ProjectedSegment s = sideOnCone();
  // On the axis the surface stands one radius nearer than the axis.
  EXPECT_EQ(surfaceDepthResidual(s, 120, 100, 490.f, 15.f, 480), 0u);
  EXPECT_EQ(surfaceDepthResidual(s, 120, 100, 495.f, 15.f, 480), 50u);
  // 6 of 10 pixels off the axis: sqrt(1 - 0.36) = 0.8 of the radius.
  EXPECT_NEAR(surfaceDepthResidual(s, 120, 106, 500.f, 15.f, 480), 80u, 1u);
  // Capped: a wrong match costs no more than the cap.
  EXPECT_EQ(surfaceDepthResidual(s, 120, 100, 700.f, 15.f, 480), 150u);
  // Tilted: the far end 40 mm farther, the surface depth follows the axis.
  ProjectedSegment t = s;
  t.zb = 540.f;
  EXPECT_NEAR(surfaceDepthResidual(t, 130, 100, 520.f, 15.f, 480), 0u, 1u);  // 3/4 along: 530 - 10
}

TEST(DepthCue, CountsOnlyWhereAViewHasDepthWithTheWeightsNormalised) {
  RatingParams p;
  p.weightDepth = 0.5f;
  ViewCues plain, measured;
  plain.skinPixels = measured.skinPixels = 100;
  measured.depth = cv::Mat1f(4, 4, 450.f);
  ParticleRating r;
  r.views.assign(1, CueSums{80, 60, 40, 40 * 200 * 200, 50, 50 * 30});  // residual 3 mm a pixel
  r.collision = 1.f;
  combineRating({&plain}, p, r);
  const float paperMix = r.mix;
  EXPECT_FALSE(depthCue(r.views, {&plain}, 15.f).has_value());
  RatingParams off = p;
  off.weightDepth = 0.f;
  combineRating({&measured}, off, r);
  EXPECT_FLOAT_EQ(r.mix, paperMix);  // weight 0: the paper's mix, depth or not
  combineRating({&measured}, p, r);
  EXPECT_NEAR(r.depth, 1.0 - 3.0 / 15.0, 1e-6);
  const double wsum = p.weightEdge + p.weightArea + p.weightCollision + p.weightDepth;
  EXPECT_NEAR(r.mix, (paperMix * (wsum - p.weightDepth) + p.weightDepth * r.depth) / wsum, 1e-6);
  // A model that shows none of the measured skin gets the cue's worst.
  r.views[0].depthPixels = r.views[0].depthResidual = 0;
  combineRating({&measured}, p, r);
  EXPECT_EQ(r.depth, 0.f);
}

// The rendered hand's stereo depth, matched about it: most of its skin gets a depth, the
// true pose's surface lies within a few mm of it, and the same pose 15 mm farther away (its
// outline nearly the same) is told apart.
TEST(StereoMatching, MeasuresTheRenderedHandsDepth) {
  WorkloadSpec spec;
  spec.particles = 1;
  spec.noiseSigma = 3;
  spec.stereoDepth = true;
  const Workload w = makeWorkload(spec);
  const cv::Mat1f& d = w.cues[0].depth;
  ASSERT_EQ(d.size(), w.cues[0].skin.size());
  const int stride = w.config.cues.stereo.stride;
  int measured = 0, skin = 0, offSkin = 0;
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      const bool lattice = x % stride == 0 && y % stride == 0;
      skin += w.cues[0].skin(y, x) && lattice ? 1 : 0;
      if (std::isfinite(d(y, x))) (w.cues[0].skin(y, x) && lattice ? measured : offSkin) += 1;
    }
  EXPECT_EQ(offSkin, 0) << "depth is kept on the skin of the stride's lattice only";
  EXPECT_GT(measured, skin / 2) << measured << " of " << skin << " skin pixels matched";
  const auto [atTruth, pixels] = residualOf(w, w.truth);
  EXPECT_GT(pixels, 40u);
  EXPECT_LT(atTruth, 4.0) << "mm, the true pose's surface against the stereo depth";
  HandState farther = w.truth;
  farther[kTz] += 15.0;
  const double away = residualOf(w, farther).first;
  std::cout << "stereo depth: " << measured << " of " << skin << " skin pixels; residual " << atTruth
            << " mm at the truth, " << away << " mm 15 mm farther\n";
  EXPECT_GT(away, atTruth + 6.0);
}

TEST(StereoMatching, StrideKeepsEveryNthPixelOfEveryNthRow) {
  WorkloadSpec spec;
  spec.particles = 1;
  const Workload w = makeWorkload(spec);
  CueExtractor ex[2] = {CueExtractor(w.camera, kLeft, w.config.cues), CueExtractor(w.camera, kRight, w.config.cues)};
  ViewCues v[2];
  for (int k = 0; k < 2; ++k) ex[k].extract(w.frames[k], v[k]);
  StereoMatchParams dense = w.config.cues.stereo, sparse = dense;
  dense.stride = 1;
  sparse.stride = 4;
  const auto window = handWindow(w.model.keypoints(w.truth), v[0].view, sparse);
  ASSERT_TRUE(window.has_value());
  StereoMatcher(dense).match(ex[0].undistorted(), ex[1].undistorted(), v[0], v[1], *window);
  const cv::Mat1f all = v[0].depth.clone();
  StereoMatcher(sparse).match(ex[0].undistorted(), ex[1].undistorted(), v[0], v[1], *window);
  int kept = 0, wrong = 0;
  for (int y = 0; y < all.rows; ++y)
    for (int x = 0; x < all.cols; ++x) {
      const float d = v[0].depth(y, x);
      if (x % 4 != 0 || y % 4 != 0) {
        wrong += std::isfinite(d) ? 1 : 0;
        continue;
      }
      const bool same = std::isfinite(d) ? d == all(y, x) : !std::isfinite(all(y, x));
      wrong += same ? 0 : 1;
      kept += std::isfinite(d) ? 1 : 0;
    }
  EXPECT_EQ(wrong, 0);
  EXPECT_GT(kept, 50);
}

// One view of a rig as the matcher is given it: its undistorted processing image and cues.
struct MatchedView {
  cv::Mat bgr;
  ViewCues cues;
};

// The view turned a quarter about its axis, its image rotated 90 degrees (clockwise or not):
// a rig whose baseline ran along the rows now runs along the columns.
MatchedView turned(const MatchedView& in, bool clockwise) {
  MatchedView out;
  const int code = clockwise ? cv::ROTATE_90_CLOCKWISE : cv::ROTATE_90_COUNTERCLOCKWISE;
  cv::rotate(in.bgr, out.bgr, code);
  cv::rotate(in.cues.skin, out.cues.skin, code);
  cv::rotate(in.cues.edge, out.cues.edge, code);
  out.cues.skinPixels = in.cues.skinPixels;
  out.cues.maxIntensity = in.cues.maxIntensity;
  const PinholeView& v = in.cues.view;
  PinholeView& t = out.cues.view;
  t = v;
  t.fx = v.fy, t.fy = v.fx, t.width = v.height, t.height = v.width;
  // Clockwise, pixel (x, y) goes to (h - 1 - y, x) and the camera's (X, Y, Z) to (-Y, X, Z).
  Eigen::Matrix3d turn;
  if (clockwise) {
    t.cx = v.height - 1 - v.cy, t.cy = v.cx;
    turn << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  } else {
    t.cx = v.cy, t.cy = v.width - 1 - v.cx;
    turn << 0, 1, 0, -1, 0, 0, 0, 0, 1;
  }
  t.R = turn * v.R;
  t.t = turn * v.t;
  return out;
}

// Any pair is matched: the default rig as it is, with its cameras' roles swapped (the
// "right" one to the left), and turned a quarter either way (one camera above the other,
// either way round). The first view's stereo depth puts the true pose's surface within a few
// mm, and the pose 15 mm farther away is told apart, as on the default rig.
TEST(StereoMatching, AnyPairSideBySideOrOneAboveTheOtherEitherWayRound) {
  WorkloadSpec spec;
  spec.particles = 1;
  spec.noiseSigma = 3;
  const Workload w = makeWorkload(spec);
  CueExtractor ex[2] = {CueExtractor(w.camera, kLeft, w.config.cues), CueExtractor(w.camera, kRight, w.config.cues)};
  MatchedView base[2];
  for (int k = 0; k < 2; ++k) {
    ex[k].extract(w.frames[k], base[k].cues);
    base[k].bgr = ex[k].undistorted().clone();
  }
  struct Rig {
    const char* name;
    MatchedView first, second;
  };
  const std::vector<Rig> rigs = {
      {"side by side", base[0], base[1]},
      {"roles swapped", base[1], base[0]},
      {"turned clockwise", turned(base[0], true), turned(base[1], true)},
      {"turned anticlockwise", turned(base[0], false), turned(base[1], false)},
  };
  ReferenceBackend ref(w.model, w.config.rating);
  for (const Rig& rig : rigs) {
    MatchedView first = rig.first;
    const auto window = handWindow(w.model.keypoints(w.truth), first.cues.view, w.config.cues.stereo);
    ASSERT_TRUE(window.has_value()) << rig.name;
    StereoMatcher(w.config.cues.stereo).match(first.bgr, rig.second.bgr, first.cues, rig.second.cues, *window);
    ASSERT_FALSE(first.cues.depth.empty()) << rig.name << ": nothing matched";
    const auto residual = [&](const HandState& pose) {
      ZBuffer z;
      const CueSums s = ref.rateView(w.model.segments(pose), first.cues, z);
      return std::pair<double, uint32_t>{s.depthPixels ? 0.1 * s.depthResidual / s.depthPixels : 99.0, s.depthPixels};
    };
    const auto [atTruth, pixels] = residual(w.truth);
    HandState farther = w.truth;
    farther[kTz] += 15.0;
    const double away = residual(farther).first;
    std::cout << rig.name << ": " << pixels << " pixels with depth; residual " << atTruth << " mm at the truth, "
              << away << " mm 15 mm farther\n";
    EXPECT_GT(pixels, 40u) << rig.name;
    EXPECT_LT(atTruth, 4.0) << rig.name;
    EXPECT_GT(away, atTruth + 6.0) << rig.name;
  }
}

// A pair the matcher cannot match is refused with a plain message naming the fix: cameras at
// one place, and a pair turned from each other (the real webcam clip's, 74 degrees apart).
TEST(StereoMatching, CoincidentOrWidelyConvergingCamerasAreRefused) {
  WorkloadSpec spec;
  spec.particles = 1;
  Workload w = makeWorkload(spec);
  const DepthWindow window{cv::Rect(100, 60, 120, 120), 300, 600};
  cv::Mat img(w.cues[0].skin.size(), CV_8UC3, cv::Scalar(90, 120, 200));
  const auto refusal = [&](const ViewCues& right) -> std::string {
    try {
      StereoMatcher(w.config.cues.stereo).match(img, img, w.cues[0], right, window);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  ViewCues same = w.cues[1];
  same.view.R = w.cues[0].view.R;
  same.view.t = w.cues[0].view.t;
  const std::string coincident = refusal(same);
  EXPECT_NE(coincident.find("one place"), std::string::npos) << coincident;
  EXPECT_NE(coincident.find("weight_depth: 0"), std::string::npos) << coincident;
  ViewCues converging = w.cues[1];
  // The right camera 300 mm to the right, turned 74 degrees back toward the left one's axis.
  converging.view.R = Eigen::AngleAxisd(-74.0 * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
  converging.view.t = -converging.view.R * Eigen::Vector3d(300, 0, 0);
  const std::string wide = refusal(converging);
  EXPECT_NE(wide.find("turned 74 degrees"), std::string::npos) << wide;
  EXPECT_NE(wide.find("weight_depth: 0"), std::string::npos) << wide;
  // Toed in by 3 degrees, as a rig put together by hand is: matched; by 16, not.
  const auto toedIn = [&](double degrees) {
    ViewCues v = w.cues[1];
    v.view.R = Eigen::AngleAxisd(-degrees * 3.14159265358979 / 180.0, Eigen::Vector3d::UnitY()).toRotationMatrix();
    v.view.t = -v.view.R * Eigen::Vector3d(90, 0, 0);
    return v;
  };
  EXPECT_EQ(refusal(toedIn(3)), "");
  EXPECT_NE(refusal(toedIn(16)).find("16 degrees"), std::string::npos);
  cv::Mat small(10, 10, CV_8UC3);
  EXPECT_THROW(StereoMatcher(w.config.cues.stereo).match(small, img, w.cues[0], w.cues[1], window), Error);
}
