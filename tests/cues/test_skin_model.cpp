// The adaptive skin model (skin_model.hpp): the fixed box until it learns; after learning
// from the hand's silhouette it finds a hand the box misses (a camera's white balance off)
// and drops skin-hued background the box takes (wood panels); one bad sample does not carry
// it away; the samples come from where they should.
#include "handtrack/cues/skin_model.hpp"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/filter/tracker_config.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"

using namespace handtrack;

namespace {

cv::Mat hsvOf(const cv::Mat& bgr) {
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  return hsv;
}

cv::Mat1b classify(const SkinModel& m, const cv::Mat& bgr) {
  cv::Mat1b mask;
  m.classify(bgr, hsvOf(bgr), mask);
  return mask;
}

// A 100x100 image of `background` with a 40x40 square of `hand` in the middle, and masks of
// the square (less a border) and of everything well away from it.
struct Patch {
  cv::Mat3b image;
  cv::Mat1b hand, away;
};

Patch patch(cv::Vec3b hand, cv::Vec3b background) {
  Patch p{cv::Mat3b(100, 100, background), cv::Mat1b(100, 100, uchar{0}), cv::Mat1b(100, 100, uchar{1})};
  p.image(cv::Rect(30, 30, 40, 40)).setTo(hand);
  p.hand(cv::Rect(32, 32, 36, 36)).setTo(1);
  p.away(cv::Rect(25, 25, 50, 50)).setTo(0);
  return p;
}

double iou(const cv::Mat1b& a, const cv::Mat1b& b) {
  const int both = cv::countNonZero((a != 0) & (b != 0)), either = cv::countNonZero((a != 0) | (b != 0));
  return either == 0 ? 0.0 : static_cast<double>(both) / either;
}

// Renders the default hand (open, the transitions' pose) in the left view with these
// options, and the true silhouette at the processing size from the renderer's depth.
struct Render {
  cv::Mat3b frame;
  cv::Mat1b truth;  // processing size
  StereoCamera camera;
};

Render render(const RenderOptions& ro, cv::Size processing) {
  const HandModel model = HandModel::defaultModel();
  Render r{cv::Mat3b(), cv::Mat1b(), defaultSyntheticCamera()};
  const Renderer renderer(r.camera, ro);
  const RenderedView v = renderer.render(model.segments(posture(model, 1, transitionsPose())), kLeft, 0);
  r.frame = v.colour;
  cv::Mat1f depth;
  cv::resize(v.depth, depth, processing, 0, 0, cv::INTER_NEAREST);
  r.truth = depth < 1e6f;
  r.truth /= 255;
  return r;
}

}  // namespace

TEST(SkinModel, IsTheFixedBoxUntilItLearns) {
  const SkinModel m;
  EXPECT_FALSE(m.learnt());
  const Patch p = patch(cv::Vec3b(90, 120, 200), cv::Vec3b(120, 140, 60));  // skin on a teal wall
  const cv::Mat1b mask = classify(m, p.image);
  EXPECT_EQ(mask(50, 50), 1);
  EXPECT_EQ(mask(5, 5), 0);
  // Grey-blue "skin" of a camera balanced for daylight under indoor light is outside the box.
  const Patch cold = patch(cv::Vec3b(150, 140, 135), cv::Vec3b(120, 140, 60));
  EXPECT_EQ(classify(m, cold.image)(50, 50), 0);
}

TEST(SkinModel, LearnsAHandTheBoxMissesAndNotItsBackground) {
  SkinModel m;
  const Patch cold = patch(cv::Vec3b(150, 140, 135), cv::Vec3b(120, 140, 60));
  m.learn(cold.image, cold.hand, cold.away, 0.2);
  ASSERT_TRUE(m.learnt());
  const cv::Mat1b mask = classify(m, cold.image);
  EXPECT_EQ(cv::countNonZero(mask(cv::Rect(30, 30, 40, 40))), 1600) << "the whole hand";
  EXPECT_EQ(cv::countNonZero(mask), 1600) << "and nothing else";
  // Too dark a pixel has no colour to judge: the prior's value range still bounds it.
  const Patch dark = patch(cv::Vec3b(15, 14, 13), cv::Vec3b(120, 140, 60));
  EXPECT_EQ(classify(m, dark.image)(50, 50), 0);
}

TEST(SkinModel, DropsSkinHuedBackgroundOfAnotherColour) {
  // A wood panel (hue about 30 deg) that the box takes for skin, beside a pinker hand.
  const cv::Vec3b hand(100, 120, 200), wood(60, 130, 190);
  SkinModel box;
  Patch p = patch(hand, cv::Vec3b(120, 140, 60));
  p.image(cv::Rect(0, 0, 20, 100)).setTo(wood);
  ASSERT_EQ(classify(box, p.image)(50, 5), 1) << "the box takes the panel for skin";
  SkinModel m;
  m.learn(p.image, p.hand, p.away, 0.2);
  const cv::Mat1b mask = classify(m, p.image);
  EXPECT_EQ(mask(50, 5), 0);
  EXPECT_EQ(mask(50, 50), 1);
}

TEST(SkinModel, OneBadSampleDoesNotCarryItAway) {
  SkinModel m;
  const cv::Vec3b hand(100, 120, 200), wall(120, 140, 60);
  const Patch good = patch(hand, wall);
  m.learn(good.image, good.hand, good.away, 0.2);
  // A frame whose "hand" lies on a blue box: at rate 0.2 the hand's colour stays skin.
  const Patch bad = patch(cv::Vec3b(200, 90, 40), wall);
  m.learn(bad.image, bad.hand, bad.away, 0.2);
  EXPECT_EQ(classify(m, good.image)(50, 50), 1);
  // Too few pixels teach nothing at all.
  SkinModel fresh;
  cv::Mat1b few(100, 100, uchar{0});
  few(cv::Rect(50, 50, 4, 4)).setTo(1);
  fresh.learn(good.image, few, good.away, 1.0);
  EXPECT_FALSE(fresh.learnt());
}

TEST(SkinModel, SamplesComeFromInsideTheSilhouetteAndFarFromIt) {
  cv::Mat1b sil(60, 80, uchar{0});
  cv::circle(sil, cv::Point(40, 30), 15, cv::Scalar(1), cv::FILLED);
  const SkinSample s = silhouetteSample(sil, 4);
  EXPECT_GT(cv::countNonZero(s.skin), 0);
  EXPECT_EQ(cv::countNonZero(s.skin & (sil == 0)), 0) << "skin only inside";
  EXPECT_LT(cv::countNonZero(s.skin), cv::countNonZero(sil)) << "less its outline";
  cv::Mat1b near;
  cv::dilate(sil, near, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(7, 7)));
  EXPECT_EQ(cv::countNonZero(s.background & near), 0) << "background only away from it";
  EXPECT_GT(cv::countNonZero(s.background), 60 * 80 / 2);

  PalmObservation palm;
  palm.box = cv::Rect2d(30, 20, 20, 20);
  const Eigen::Vector2d k[] = {{40, 38}, {33, 23}, {38, 21}, {43, 22}, {47, 25}, {34, 33}, {31, 28}};
  for (int i = 0; i < kPalmKeypoints; ++i) palm.keypoints[i] = k[i];
  const SkinSample ps = palmSample(palm, cv::Size(80, 60));
  const cv::Rect inBox(30, 20, 21, 21);
  EXPECT_GT(cv::countNonZero(ps.skin), 100);
  EXPECT_EQ(cv::countNonZero(ps.skin(inBox)), cv::countNonZero(ps.skin)) << "inside the palm's box";
  EXPECT_EQ(ps.background(30, 40), 0) << "the fingers above the palm are not background";
  EXPECT_EQ(ps.background(5, 5), 1);
}

TEST(SkinModel, FindsARenderedHandUnderAColdWhiteBalance) {
  // A camera balanced for daylight under indoor light (B 1.25, R 0.75): the fixed box misses
  // the hand; taught by its silhouette once (what a palm found in both views gives), the
  // cue images find it.
  RenderOptions ro;
  ro.whiteBalance = cv::Vec3f(1.25f, 1.f, 0.75f);
  const CueParams params = defaultTrackerConfig().cues;
  const Render r = render(ro, params.processing);
  CueExtractor cues(r.camera, kLeft, params);
  ViewCues v;
  cues.extract(r.frame, v);
  ASSERT_GT(cv::countNonZero(r.truth), 2000);
  EXPECT_LT(iou(v.skin, r.truth), 0.3) << "the box should miss this hand";
  cues.learnSkin(silhouetteSample(r.truth, 4), params.skinLearnRate);
  ViewCues again = v;
  again.skin = v.skin.clone();
  cues.remask(again);  // this frame's masks with what was learnt
  cues.extract(r.frame, v);
  EXPECT_GT(iou(v.skin, r.truth), 0.85);
  EXPECT_EQ(cv::norm(again.skin, v.skin, cv::NORM_INF), 0.0) << "remask() is extract() without its undistortion";
  EXPECT_EQ(cv::norm(again.edge, v.edge, cv::NORM_INF), 0.0);
  EXPECT_EQ(again.skinPixels, v.skinPixels);
  // The silhouette the tracker teaches with is the model's own.
  const HandModel model = HandModel::defaultModel();
  const cv::Mat1b sil = handSilhouette(model.segments(posture(model, 1, transitionsPose())), v.view);
  EXPECT_GT(iou(sil, r.truth), 0.85);
}

TEST(SkinModel, DropsRenderedWoodPanelsOnceTaught) {
  RenderOptions ro;
  ro.seed = 3;
  ro.skinObjects = 10;
  const CueParams params = defaultTrackerConfig().cues;
  const Render r = render(ro, params.processing);
  CueExtractor cues(r.camera, kLeft, params);
  ViewCues v;
  cues.extract(r.frame, v);
  const int before = cv::countNonZero(v.skin & (r.truth == 0));
  cues.learnSkin(silhouetteSample(r.truth, 4), params.skinLearnRate);
  cues.extract(r.frame, v);
  const int after = cv::countNonZero(v.skin & (r.truth == 0));
  EXPECT_GT(before, cv::countNonZero(r.truth)) << "the panels add more skin than the hand";
  // Panels of the hand's own hue stay (seed 3: 0.55 of them); the others go.
  EXPECT_LT(after, 0.75 * before);
  EXPECT_GT(cv::countNonZero(v.skin & r.truth), 0.9 * cv::countNonZero(r.truth));
}
