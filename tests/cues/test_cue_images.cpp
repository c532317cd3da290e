#include "handtrack/cues/cue_images.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "handtrack/common/errors.hpp"

namespace {

using handtrack::CueExtractor;
using handtrack::CueParams;
using handtrack::kLeft;
using handtrack::kRight;
using handtrack::StereoCamera;
using handtrack::ViewCues;

const std::string kStb = std::string(HANDTRACK_TEST_DATA_DIR) + "/stb_b1counting_frame0";
const cv::Size kFull(640, 480);
const cv::Size kSmall(320, 240);
const cv::Scalar kBlue(180, 90, 40);     // BGR: hue about 105, far from skin
const cv::Scalar kSkin(110, 140, 200);   // BGR: hue 10, S 115, V 200
const cv::Point kCentre(320, 240);
const cv::Size kAxes(120, 80);

// 640x480, f = 525, principal point at the centre, no distortion, 60 mm baseline.
StereoCamera testCamera() {
  handtrack::CameraIntrinsics in;
  in.K = cv::Matx33d(525, 0, 319.5, 0, 525, 239.5, 0, 0, 1);
  in.distortion = cv::Mat::zeros(1, 5, CV_64F);
  return StereoCamera::fromParts(kFull, in, in, cv::Matx33d::eye(), cv::Vec3d(-60, 0, 0));
}

cv::Mat3b ellipseFrame(const cv::Scalar& skin, const cv::Scalar& background = kBlue) {
  cv::Mat3b f(kFull, cv::Vec3b(0, 0, 0));
  f.setTo(background);
  cv::ellipse(f, kCentre, kAxes, 0, 0, 360, skin, cv::FILLED);
  return f;
}

// The ellipse at processing resolution: full-resolution coverage of each 2x2 block >= 1/2.
cv::Mat1b ellipseTruth() {
  cv::Mat1b full(kFull, uchar{0});
  cv::ellipse(full, kCentre, kAxes, 0, 0, 360, cv::Scalar(255), cv::FILLED);
  cv::Mat1b small;
  cv::resize(full, small, kSmall, 0, 0, cv::INTER_AREA);
  return small >= 128;
}

cv::Mat1b within(const cv::Mat1b& mask, int radius) {
  cv::Mat1b out;
  cv::dilate(mask, out, cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                                  cv::Size(2 * radius + 1, 2 * radius + 1)));
  return out;
}

cv::Mat1b shrunk(const cv::Mat1b& mask, int radius) {
  cv::Mat1b out;
  cv::erode(mask, out, cv::getStructuringElement(cv::MORPH_ELLIPSE,
                                                 cv::Size(2 * radius + 1, 2 * radius + 1)));
  return out;
}

double iou(const cv::Mat1b& a, const cv::Mat1b& b) {
  const cv::Mat1b ab = (a != 0) & (b != 0), either = (a != 0) | (b != 0);
  return static_cast<double>(cv::countNonZero(ab)) / cv::countNonZero(either);
}

ViewCues extractWith(const cv::Mat& frame, const CueParams& p = {}, int view = kLeft) {
  CueExtractor ex(testCamera(), view, p);
  ViewCues out;
  ex.extract(frame, out);
  return out;
}

cv::Mat3b uniformHsv(int h, int s, int v) {
  cv::Mat3b hsv(kFull, cv::Vec3b(static_cast<uchar>(h), static_cast<uchar>(s),
                                 static_cast<uchar>(v)));
  cv::Mat3b bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);
  return bgr;
}

double skinFraction(const ViewCues& c) {
  return static_cast<double>(c.skinPixels) / static_cast<double>(c.skin.total());
}

TEST(CueImagesMask, EllipseIsFoundAndNothingElse) {
  const ViewCues c = extractWith(ellipseFrame(kSkin));
  const cv::Mat1b truth = ellipseTruth();
  ASSERT_EQ(c.skin.size(), kSmall);
  EXPECT_GT(iou(c.skin, truth), 0.95);
  // Nothing more than a pixel away from the ellipse is skin.
  EXPECT_EQ(cv::countNonZero(c.skin & ~within(truth, 1)), 0);
  EXPECT_EQ(c.skinPixels, cv::countNonZero(c.skin));
}

TEST(CueImagesMask, IsZeroOne) {
  const ViewCues c = extractWith(ellipseFrame(kSkin));
  double lo = 0, hi = 0;
  cv::minMaxLoc(c.skin, &lo, &hi);
  EXPECT_EQ(lo, 0.0);
  EXPECT_EQ(hi, 1.0);
}

TEST(CueImagesMask, HueWrapsThroughRed) {
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(175, 150, 180))), 1.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(5, 150, 180))), 1.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(90, 150, 180))), 0.0);  // cyan
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(150, 150, 180))), 0.0);  // magenta
  // A range that does not wrap leaves the reds out.
  CueParams p;
  p.skin.hueLo = 3;
  p.skin.hueHi = 20;
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(175, 150, 180), p)), 0.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(10, 150, 180), p)), 1.0);
}

TEST(CueImagesMask, SaturationAndValueBoundsApply) {
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(10, 10, 180))), 0.0);  // near grey
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(10, 150, 10))), 0.0);  // near black
}

TEST(CueImagesMask, DarkAndLightSkinTonesFound) {
  const cv::Mat1b truth = ellipseTruth();
  for (const cv::Scalar& tone : {cv::Scalar(35, 55, 95), cv::Scalar(160, 180, 230)}) {
    SCOPED_TRACE(testing::Message() << "BGR " << tone[0] << "," << tone[1] << "," << tone[2]);
    const ViewCues c = extractWith(ellipseFrame(tone));
    EXPECT_GT(iou(c.skin, truth), 0.95);
  }
}

TEST(CueImagesMask, OpeningRemovesSpeckle) {
  // One skin pixel at processing resolution: a 2x2 block of the full frame.
  cv::Mat3b f(kFull, cv::Vec3b(0, 0, 0));
  f.setTo(kBlue);
  f(cv::Rect(100, 100, 2, 2)).setTo(kSkin);
  EXPECT_EQ(extractWith(f).skinPixels, 0);
  CueParams none;
  none.morphologyRadius = 0;
  const ViewCues raw = extractWith(f, none);
  EXPECT_EQ(raw.skinPixels, 1);
  EXPECT_EQ(raw.skin(50, 50), 1);
}

TEST(CueImagesEdge, OnlyNearTheEllipseBorder) {
  const ViewCues c = extractWith(ellipseFrame(kSkin));
  const cv::Mat1b truth = ellipseTruth();
  const cv::Mat1b border = within(truth, 1) & ~shrunk(truth, 1);
  const cv::Mat1b farInside = shrunk(truth, 4), farOutside = ~within(truth, 4);
  EXPECT_EQ(cv::countNonZero(c.edge & farInside), 0);
  EXPECT_EQ(cv::countNonZero(c.edge & farOutside), 0);
  // Almost the whole outline carries an edge, and the strongest reach MaxIntensity (to the
  // rounding of the percentile).
  const cv::Mat1b onBorder = (c.edge > 0) & border;
  EXPECT_GT(cv::countNonZero(onBorder), 0.95 * cv::countNonZero(border));
  double hi = 0;
  cv::minMaxLoc(c.edge, nullptr, &hi);
  EXPECT_GE(hi, 254.0);
  EXPECT_EQ(c.maxIntensity, 255);
}

TEST(CueImagesEdge, NothingOutsideTheDilatedMask) {
  // A strong non-skin edge (blue to white) far from the hand is cut away.
  cv::Mat3b f = ellipseFrame(kSkin);
  f(cv::Rect(0, 0, 100, 480)).setTo(cv::Scalar(255, 255, 255));
  const ViewCues c = extractWith(f);
  EXPECT_EQ(cv::countNonZero(c.edge.colRange(0, 60)), 0);
}

TEST(CueImagesEdge, ContrastIsNormalisedAcrossTones) {
  // Dark skin on the blue wall has a much weaker grey-level step than light skin; after
  // normalisation both outlines should be about equally strong.
  const cv::Mat1b border = within(ellipseTruth(), 1) & ~shrunk(ellipseTruth(), 1);
  const double dark = cv::mean(extractWith(ellipseFrame({35, 55, 95})).edge, border)[0];
  const double light = cv::mean(extractWith(ellipseFrame({160, 180, 230})).edge, border)[0];
  EXPECT_GT(dark, 100.0);
  EXPECT_GT(light, 100.0);
  EXPECT_LT(std::abs(dark - light), 0.25 * std::max(dark, light));
}

TEST(CueImagesEdge, FlatSkinIsNotStretchedToNoise) {
  // All skin, one faint 2-level step: below the normalisation floor, so it stays faint.
  cv::Mat3b f(kFull, cv::Vec3b(110, 140, 200));
  f(cv::Rect(320, 0, 320, 480)).setTo(cv::Scalar(112, 142, 202));
  double hi = 0;
  cv::minMaxLoc(extractWith(f).edge, nullptr, &hi);
  EXPECT_GT(hi, 0.0);
  EXPECT_LT(hi, 128.0);
}

TEST(CueImagesInput, FrameSizeMismatchThrowsNamingSizes) {
  CueExtractor left(testCamera(), kLeft, {});
  CueExtractor right(testCamera(), kRight, {});
  ViewCues out;
  const cv::Mat3b wrong(cv::Size(320, 240), cv::Vec3b(0, 0, 0));
  try {
    left.extract(wrong, out);
    FAIL() << "no error";
  } catch (const handtrack::Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("left"), std::string::npos) << m;
    EXPECT_NE(m.find("320x240"), std::string::npos) << m;
    EXPECT_NE(m.find("640x480"), std::string::npos) << m;
  }
  try {
    right.extract(wrong, out);
    FAIL() << "no error";
  } catch (const handtrack::Error& e) {
    EXPECT_NE(std::string(e.what()).find("right"), std::string::npos) << e.what();
  }
}

// The next frame's model-free images made ahead (another thread may make them) leave the
// current frame's images in use until extractPrepared(); the cues are then extract()'s.
TEST(CueImagesInput, AFramePreparedAheadGivesExtractsCuesAndLeavesTheCurrentOnesInUse) {
  const cv::Mat3b a = ellipseFrame(kSkin);
  cv::Mat3b b(kFull, cv::Vec3b(0, 0, 0));
  b.setTo(kBlue);
  cv::ellipse(b, cv::Point(250, 200), cv::Size(90, 110), 30, 0, 360, kSkin, cv::FILLED);
  CueExtractor ex(testCamera(), kLeft, {});
  ViewCues atA, again, atB;
  ex.extract(a, atA);
  ex.prepare(b, kSmall);
  ex.remask(again);  // still frame a's images
  EXPECT_EQ(cv::countNonZero(atA.skin != again.skin), 0);
  EXPECT_EQ(cv::countNonZero(atA.edge != again.edge), 0);
  CueExtractor onlyA(testCamera(), kLeft, {});
  ViewCues unused;
  onlyA.extract(a, unused);
  EXPECT_EQ(cv::norm(ex.undistorted(), onlyA.undistorted(), cv::NORM_INF), 0.0);
  ex.extractPrepared(atB);
  const ViewCues direct = extractWith(b);
  EXPECT_EQ(cv::countNonZero(atB.skin != direct.skin), 0);
  EXPECT_EQ(cv::countNonZero(atB.edge != direct.edge), 0);
  EXPECT_NE(cv::countNonZero(atB.skin != atA.skin), 0) << "the two frames must differ for the test to tell";
  // Once used, a prepared frame is gone; a bad frame is refused by prepare() as by extract().
  EXPECT_THROW(ex.extractPrepared(atB), handtrack::Error);
  EXPECT_THROW(ex.prepare(cv::Mat3b(cv::Size(320, 240)), kSmall), handtrack::Error);
}

TEST(CueImagesInput, UnsupportedTypeThrows) {
  CueExtractor ex(testCamera(), kLeft, {});
  ViewCues out;
  EXPECT_THROW(ex.extract(cv::Mat(kFull, CV_16UC3, cv::Scalar(0)), out), handtrack::Error);
  EXPECT_THROW(ex.extract(cv::Mat(), out), handtrack::Error);
}

TEST(CueImagesInput, BgraAndGreyAreAccepted) {
  const cv::Mat3b bgr = ellipseFrame(kSkin);
  cv::Mat bgra, grey;
  cv::cvtColor(bgr, bgra, cv::COLOR_BGR2BGRA);
  cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
  const ViewCues a = extractWith(bgr), b = extractWith(bgra), g = extractWith(grey);
  EXPECT_EQ(cv::countNonZero(a.skin != b.skin), 0);
  EXPECT_EQ(cv::countNonZero(a.edge != b.edge), 0);
  EXPECT_EQ(g.skinPixels, 0);  // no colour, no skin
}

TEST(CueImagesInput, FrameIsUndistortedToTheProcessingView) {
  handtrack::CameraIntrinsics in;
  in.K = cv::Matx33d(525, 0, 319.5, 0, 525, 239.5, 0, 0, 1);
  in.distortion = (cv::Mat_<double>(1, 5) << -0.2, 0.05, 0, 0, 0);
  const StereoCamera cam =
      StereoCamera::fromParts(kFull, in, in, cv::Matx33d::eye(), cv::Vec3d(-60, 0, 0));
  const cv::Mat3b f = ellipseFrame(kSkin);
  CueExtractor ex(cam, kLeft, {});
  ViewCues out;
  ex.extract(f, out);
  // Undistorted at full resolution, then averaged down to the processing size.
  cv::Mat map1, map2, full, expected;
  cam.undistortMaps(kLeft, kFull, map1, map2);
  cv::remap(f, full, map1, map2, cv::INTER_LINEAR);
  cv::resize(full, expected, kSmall, 0, 0, cv::INTER_AREA);
  EXPECT_EQ(cv::norm(ex.undistorted(), expected, cv::NORM_INF), 0.0);
  EXPECT_EQ(out.view.width, 320);
  EXPECT_DOUBLE_EQ(out.view.fx, cam.pinholeView(kLeft, kSmall).fx);
}

// A camera of more than twice the processing resolution (1280x960) is undistorted straight
// to twice the processing size and averaged down from there: the same skin and nearly the
// same edges as undistorting the full frame, for a quarter of the pixels.
TEST(CueImagesInput, ALargeFrameIsUndistortedAtTwiceTheProcessingSize) {
  const cv::Size big(1280, 960);
  handtrack::CameraIntrinsics in;
  in.K = cv::Matx33d(1050, 0, 639.5, 0, 1050, 479.5, 0, 0, 1);
  in.distortion = (cv::Mat_<double>(1, 5) << -0.2, 0.05, 0, 0, 0);
  const StereoCamera cam = StereoCamera::fromParts(big, in, in, cv::Matx33d::eye(), cv::Vec3d(-60, 0, 0));
  cv::Mat3b f(big, cv::Vec3b(180, 90, 40));
  cv::ellipse(f, cv::Point(640, 480), cv::Size(240, 160), 0, 0, 360, kSkin, cv::FILLED);
  cv::ellipse(f, cv::Point(640, 480), cv::Size(80, 40), 30, 0, 360, kSkin * 0.8, cv::FILLED);
  CueExtractor ex(cam, kLeft, {});
  ViewCues out;
  ex.extract(f, out);
  cv::Mat map1, map2, work, expected;
  cam.undistortMaps(kLeft, cv::Size(640, 480), map1, map2);
  cv::remap(f, work, map1, map2, cv::INTER_LINEAR);
  cv::resize(work, expected, kSmall, 0, 0, cv::INTER_AREA);
  EXPECT_EQ(cv::norm(ex.undistorted(), expected, cv::NORM_INF), 0.0);
  // Against the full frame undistorted and averaged down.
  cv::Mat full, fromFull;
  cam.undistortMaps(kLeft, big, map1, map2);
  cv::remap(f, full, map1, map2, cv::INTER_LINEAR);
  cv::resize(full, fromFull, kSmall, 0, 0, cv::INTER_AREA);
  EXPECT_LT(cv::norm(ex.undistorted(), fromFull, cv::NORM_L1) / fromFull.total(), 2.0)
      << "mean absolute difference per pixel, three channels";
  EXPECT_GT(cv::countNonZero(out.skin), 0.9 * CV_PI * 60 * 40);  // the ellipse, a quarter the size
  // The inner ellipse's outline, a faint step inside the skin, is kept as an edge.
  cv::Mat1b outline(kSmall, uchar{0});
  cv::ellipse(outline, cv::Point(160, 120), cv::Size(20, 10), 30, 0, 360, cv::Scalar(1), 3);
  cv::Mat1b strong = (out.edge > 64) & outline;
  EXPECT_GT(cv::countNonZero(strong), 0.15 * cv::countNonZero(outline)) << "a third of a 3-pixel band is its outline";
}

TEST(CueImagesLearn, UniformRegionIncludesItsColourOnly) {
  const cv::Scalar sample(60, 120, 200);
  const cv::Mat3b f = ellipseFrame(sample);
  CueParams p;
  p.skin = handtrack::learnSkinThresholds(f, cv::Rect(300, 220, 40, 40));
  const cv::Mat1b truth = ellipseTruth();
  EXPECT_GT(iou(extractWith(f, p).skin, truth), 0.95);  // the colour, not the blue wall
  EXPECT_EQ(extractWith(ellipseFrame(cv::Scalar(200, 200, 60)), p).skinPixels, 0);  // cyan
}

TEST(CueImagesLearn, RedSampleWrapsTheHueRange) {
  const cv::Mat3b f = uniformHsv(178, 140, 160);
  const handtrack::SkinThresholds t = handtrack::learnSkinThresholds(f, cv::Rect(0, 0, 50, 50));
  EXPECT_GT(t.hueLo, t.hueHi);  // wraps through 0
  CueParams p;
  p.skin = t;
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(178, 140, 160), p)), 1.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(1, 140, 160), p)), 1.0);    // within margin
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(15, 140, 160), p)), 0.0);   // too yellow
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(178, 20, 160), p)), 0.0);   // too grey
}

TEST(CueImagesLearn, SampleAcrossTheHueSeamStaysNarrow) {
  // Half the sample at hue 176, half at 3: 7 units apart around the circle, not 173.
  cv::Mat3b f = uniformHsv(176, 140, 160);
  uniformHsv(3, 140, 160)(cv::Rect(0, 0, 320, 480)).copyTo(f(cv::Rect(0, 0, 320, 480)));
  CueParams p;
  p.skin = handtrack::learnSkinThresholds(f, cv::Rect(300, 200, 40, 40));
  EXPECT_GT(p.skin.hueLo, p.skin.hueHi);
  EXPECT_EQ(skinFraction(extractWith(f, p)), 1.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(90, 140, 160), p)), 0.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(20, 140, 160), p)), 0.0);
  EXPECT_EQ(skinFraction(extractWith(uniformHsv(160, 140, 160), p)), 0.0);
}

TEST(CueImagesLearn, MarginsWidenAndClamp) {
  const cv::Mat3b f = uniformHsv(10, 240, 30);
  cv::Mat3b hsv;
  cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);  // what the sample holds after 8-bit rounding
  const cv::Vec3b c = hsv(0, 0);
  ASSERT_GT(c[1], 230);
  ASSERT_LT(c[2], 40);
  const handtrack::SkinThresholds t = handtrack::learnSkinThresholds(f, cv::Rect(0, 0, 8, 8));
  EXPECT_EQ(t.hueLo, c[0] - 5);
  EXPECT_EQ(t.hueHi, c[0] + 5);
  EXPECT_EQ(t.satLo, c[1] - 25);
  EXPECT_EQ(t.satHi, 255);  // clamped
  EXPECT_EQ(t.valLo, 0);    // clamped
  EXPECT_EQ(t.valHi, c[2] + 40);
}

TEST(CueImagesLearn, RegionOutsideTheFrameThrows) {
  const cv::Mat3b f = ellipseFrame(kSkin);
  EXPECT_THROW(handtrack::learnSkinThresholds(f, cv::Rect(600, 400, 100, 100)), handtrack::Error);
  EXPECT_THROW(handtrack::learnSkinThresholds(f, cv::Rect(-1, 0, 10, 10)), handtrack::Error);
  EXPECT_THROW(handtrack::learnSkinThresholds(f, cv::Rect(10, 10, 0, 10)), handtrack::Error);
  try {
    handtrack::learnSkinThresholds(f, cv::Rect(600, 400, 100, 100));
  } catch (const handtrack::Error& e) {
    EXPECT_NE(std::string(e.what()).find("640x480"), std::string::npos) << e.what();
  }
}

std::vector<Eigen::Vector3d> stbKeypoints() {
  std::ifstream in(kStb + "/truth.jsonl");
  std::string line;
  std::getline(in, line);
  const auto j = nlohmann::json::parse(line);
  std::vector<Eigen::Vector3d> kp;
  for (const auto& p : j.at("keypoints_mm"))
    kp.emplace_back(p.at(0).get<double>(), p.at(1).get<double>(), p.at(2).get<double>());
  return kp;
}

TEST(CueImagesStb, FingersOfTheRealFrameAreSkin) {
  const StereoCamera cam = StereoCamera::load(kStb + "/calib.yml");
  const std::vector<Eigen::Vector3d> kp = stbKeypoints();
  ASSERT_EQ(kp.size(), 21u);
  for (const int view : {kLeft, kRight}) {
    SCOPED_TRACE(view == kLeft ? "left" : "right");
    const cv::Mat frame =
        cv::imread(kStb + (view == kLeft ? "/left/000000.png" : "/right/000000.png"));
    ASSERT_FALSE(frame.empty());
    CueParams p;
    CueExtractor ex(cam, view, p);
    ViewCues c;
    ex.extract(frame, c);
    // Fingers (keypoints 5-20) projected at processing resolution.
    const handtrack::PinholeView v = cam.pinholeView(view, p.processing);
    std::vector<cv::Point> pts, hull;
    for (size_t k = 5; k < kp.size(); ++k) {
      const Eigen::Vector3d x = v.R * kp[k] + v.t;
      pts.emplace_back(cvRound(v.fx * x.x() / x.z() + v.cx), cvRound(v.fy * x.y() / x.z() + v.cy));
    }
    cv::convexHull(pts, hull);
    cv::Mat1b inHull(c.skin.size(), uchar{0});
    cv::fillConvexPoly(inHull, hull, cv::Scalar(1));
    const double found = cv::countNonZero(c.skin & inHull);
    EXPECT_GT(found / cv::countNonZero(inHull), 0.6);
    // The pink floral wall above the hand (in both views) is mostly not skin.
    const cv::Mat1b wall = c.skin(cv::Rect(150, 0, 170, 70));
    EXPECT_LT(cv::countNonZero(wall), 0.05 * static_cast<double>(wall.total()));
  }
}

TEST(CueImagesExtractor, IsDeterministic) {
  const cv::Mat frame = cv::imread(kStb + "/left/000000.png");
  ASSERT_FALSE(frame.empty());
  const StereoCamera cam = StereoCamera::load(kStb + "/calib.yml");
  CueExtractor a(cam, kLeft, {}), b(cam, kLeft, {});
  ViewCues x, y, z;
  a.extract(frame, x);
  b.extract(frame, y);
  a.extract(frame, z);
  for (const ViewCues* o : {&y, &z}) {
    EXPECT_EQ(cv::norm(x.skin, o->skin, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(x.edge, o->edge, cv::NORM_INF), 0.0);
    EXPECT_EQ(x.skinPixels, o->skinPixels);
  }
}

TEST(CueImagesExtractor, DoesNotReallocateOnTheSecondFrame) {
  for (const int type : {CV_8UC3, CV_8UC4, CV_8UC1}) {
    SCOPED_TRACE(type);
    cv::Mat first = ellipseFrame(kSkin), second = ellipseFrame(cv::Scalar(35, 55, 95));
    const int code = type == CV_8UC4 ? cv::COLOR_BGR2BGRA : cv::COLOR_BGR2GRAY;
    if (type != CV_8UC3) {
      cv::cvtColor(first, first, code);
      cv::cvtColor(second, second, code);
    }
    CueExtractor ex(testCamera(), kLeft, {});
    ViewCues out;
    ex.extract(first, out);
    const uchar* skin = out.skin.data;
    const uchar* edge = out.edge.data;
    const uchar* small = ex.undistorted().data;
    ex.extract(second, out);
    EXPECT_EQ(out.skin.data, skin);
    EXPECT_EQ(out.edge.data, edge);
    EXPECT_EQ(ex.undistorted().data, small);
  }
}

}  // namespace
