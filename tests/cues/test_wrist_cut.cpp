// The wrist cut (wrist_cut.hpp) and `synth --forearm`: a rendered bare forearm is cut off at
// the true hand's wrist while the hand's own skin stays, no cut is made where the hand's axis
// points at the camera, and the forearm adds skin to the frame without changing its truth.
#include "handtrack/cues/wrist_cut.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "handtrack/cues/cue_images.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/synth/synthetic_sequence.hpp"
#include "handtrack/filter/tracker_config.hpp"
#include "temp_dir.hpp"

using namespace handtrack;
using handtrack::testing::TempDir;

namespace {

struct Scene {
  ViewCues withArm, handOnly;
  Segments segs;
};

// The default camera's left view of `state`, with and without a forearm, through the
// tracker's default cue extraction.
Scene render(const HandState& state) {
  const HandModel model = HandModel::defaultModel();
  const StereoCamera camera = defaultSyntheticCamera();
  const Renderer renderer(camera, RenderOptions{});
  Scene s;
  s.segs = model.segments(state);
  const Segment arm = forearmSegment(model.keypoints(state), Forearm{}, 1.0, 0);
  const CueParams params = defaultTrackerConfig().cues;
  CueExtractor a(camera, kLeft, params), b(camera, kLeft, params);
  a.extract(renderer.render(s.segs, kLeft, 0, {arm}).colour, s.withArm, params.processing);
  b.extract(renderer.render(s.segs, kLeft, 0).colour, s.handOnly, params.processing);
  return s;
}

int countAnd(const cv::Mat1b& a, const cv::Mat1b& b) {
  cv::Mat1b both;
  cv::bitwise_and(a != 0, b != 0, both);
  return cv::countNonZero(both);
}

TEST(WristCut, CutsTheForearmAndKeepsTheHand) {
  const HandModel model = HandModel::defaultModel();
  const Scene s = render(posture(model, 1, transitionsPose()));
  const int arm = s.withArm.skinPixels - s.handOnly.skinPixels;
  ASSERT_GT(arm, s.handOnly.skinPixels / 3) << "the forearm should add much skin";

  WristCutParams p;
  p.marginMm = 15;
  const auto line = wristLine(s.withArm.view, s.segs, p);
  ASSERT_TRUE(line.has_value());
  EXPECT_GT(line->ny, 0.9) << "an upright hand's forearm lies below it";
  const ViewCues cut = cutAtWrist(s.withArm, *line);
  EXPECT_EQ(cut.skinPixels, cv::countNonZero(cut.skin));
  EXPECT_EQ(cut.sequence, s.withArm.sequence);
  // Nearly all the hand stays; most of the forearm goes, the rest being the band of it
  // between the wrist and the line.
  EXPECT_GE(countAnd(cut.skin, s.handOnly.skin), 0.995 * s.handOnly.skinPixels);
  EXPECT_LT(cut.skinPixels - s.handOnly.skinPixels, arm / 4);
  // Edges go with the skin: none is left beyond the line.
  for (int y = 0; y < cut.edge.rows; ++y)
    for (int x = 0; x < cut.edge.cols; ++x)
      if ((x - line->x) * line->nx + (y - line->y) * line->ny > 1.0) {
        ASSERT_EQ(cut.skin(y, x), 0) << x << "," << y;
        ASSERT_EQ(cut.edge(y, x), 0) << x << "," << y;
      }
  // The input is not touched.
  EXPECT_EQ(cv::countNonZero(s.withArm.skin), s.withArm.skinPixels);
}

// The neutral band before the line is half skin on every row, whatever its skin was, so a
// model gains there what it loses; before the band and past the line nothing changes.
TEST(WristCut, TheNeutralBandIsHalfSkinOnEveryRow) {
  const Scene s = render(posture(HandModel::defaultModel(), 1, transitionsPose()));
  WristCutParams p;
  p.marginMm = 15;
  const std::optional<WristLine> line = wristLine(s.withArm.view, s.segs, p);
  ASSERT_TRUE(line.has_value());
  EXPECT_NEAR(line->neutralPx, line->pxPerMm * p.neutralMm, 1e-9);
  ASSERT_GT(line->neutralPx, 5.0);
  const ViewCues cut = cutAtWrist(s.withArm, *line);
  const ViewCues band = thinNeutralBand(cut, *line);
  EXPECT_EQ(band.skinPixels, cv::countNonZero(band.skin));
  int inBand = 0, keptInBand = 0;
  for (int y = 0; y < cut.skin.rows; ++y) {
    int rowSkin = 0, rowKept = 0;
    for (int x = 0; x < cut.skin.cols; ++x) {
      const double d = (x - line->x) * line->nx + (y - line->y) * line->ny;
      if (d > -line->neutralPx + 1.0 && d < -1.0) {
        rowSkin += cut.skin(y, x) != 0;
        rowKept += band.skin(y, x) != 0;
      } else if (d < -line->neutralPx - 1.0 || d > 1.0) {
        ASSERT_EQ(band.skin(y, x), cut.skin(y, x)) << x << "," << y;
      }
    }
    if (rowSkin >= 10) {
      EXPECT_NEAR(rowKept, rowSkin / 2.0, 0.1 * rowSkin + 1) << "row " << y;
    }
    inBand += rowSkin;
    keptInBand += rowKept;
  }
  ASSERT_GT(inBand, 200) << "the band crosses the wrist's skin";
  EXPECT_NEAR(keptInBand, inBand / 2.0, 0.05 * inBand);
  EXPECT_EQ(cv::countNonZero(band.edge != cut.edge), 0) << "edges are kept";
  // No band: the cut as it is.
  WristLine none = *line;
  none.neutralPx = 0;
  EXPECT_EQ(cv::countNonZero(thinNeutralBand(cut, none).skin != cut.skin), 0);
}

TEST(WristCut, NoCutWhenOffOrSeenEndOn) {
  const HandModel model = HandModel::defaultModel();
  const HandState upright = posture(model, 1, transitionsPose());
  const PinholeView view = defaultSyntheticCamera().pinholeView(kLeft, {320, 240});
  WristCutParams off;
  off.marginMm = 0;
  EXPECT_FALSE(wristLine(view, model.segments(upright), off).has_value());
  WristCutParams on;
  on.marginMm = 15;
  EXPECT_TRUE(wristLine(view, model.segments(upright), on).has_value());
  // Tipped 75 degrees about x: the palm's axis nearly along the line of sight.
  HandState tipped = upright;
  tipped[kRx] = 1.3;
  EXPECT_FALSE(wristLine(view, model.segments(tipped), on).has_value());
}

// The cut is made only where skin goes on past the line (a bare forearm), not at a sleeve.
TEST(WristCut, LooksForAForearmPastTheLine) {
  const HandModel model = HandModel::defaultModel();
  const Scene s = render(posture(model, 1, transitionsPose()));
  WristCutParams p;
  p.marginMm = 15;
  const auto line = wristLine(s.withArm.view, s.segs, p);
  ASSERT_TRUE(line.has_value());
  EXPECT_GT(line->pxPerMm, 0.0);
  const double arm = skinRunBeyondMm(s.withArm, *line, 20.0);
  EXPECT_GE(arm, defaultTrackerConfig().wristCut.minForearmMm) << "the forearm runs on past the cut";
  EXPECT_LT(skinRunBeyondMm(s.handOnly, *line, 20.0), 5.0) << "a sleeved wrist has nothing past it";
}

// A bent wrist is followed, and the run ends where the arm does or at the image's edge.
TEST(WristCut, ForearmRunFollowsABendAndStopsAtItsEnd) {
  ViewCues v;
  v.skin = cv::Mat1b::zeros(240, 300);
  const WristLine line{100.0, 40.0, 0.0, 1.0, 2.0};  // 2 px a mm, the arm below y = 40
  // An arm 24 px wide (12 mm), leaving at 30 degrees to the axis, 120 px (60 mm) long.
  const double slope = std::tan(30.0 * 3.14159265 / 180.0);
  for (int y = 40; y < 160; ++y) {
    const int cx = static_cast<int>(std::lround(100 + slope * (y - 40)));
    for (int x = cx - 12; x <= cx + 12; ++x) v.skin(y, x) = 1;
  }
  EXPECT_NEAR(skinRunBeyondMm(v, line, 6.0), 60.0, 3.0);
  // The same arm to the image's bottom edge: the run ends there.
  for (int y = 160; y < 240; ++y) {
    const int cx = static_cast<int>(std::lround(100 + slope * (y - 40)));
    for (int x = std::max(0, cx - 12); x <= std::min(299, cx + 12); ++x) v.skin(y, x) = 1;
  }
  EXPECT_NEAR(skinRunBeyondMm(v, line, 6.0), 100.0, 3.0);
  // No scale, no run.
  EXPECT_EQ(skinRunBeyondMm(v, WristLine{100.0, 40.0, 0.0, 1.0, 0.0}, 6.0), 0.0);
}

TEST(WristCut, ForearmAddsSkinNotTruth) {
  TempDir dir;
  SynthOptions o;
  o.frames = 3;
  o.outDir = dir.path("plain");
  const HandModel model = HandModel::defaultModel();
  ASSERT_EQ(writeSyntheticSequence(o, model, defaultSyntheticCamera()), 3);
  o.outDir = dir.path("arm");
  o.forearm = Forearm{};
  ASSERT_EQ(writeSyntheticSequence(o, model, defaultSyntheticCamera()), 3);
  const std::filesystem::path root = dir.path();
  const auto read = [](const std::filesystem::path& p) {
    std::ifstream f(p);
    return std::string(std::istreambuf_iterator<char>(f), {});
  };
  EXPECT_EQ(read(root / "plain" / "truth.jsonl"), read(root / "arm" / "truth.jsonl"));
  const cv::Mat plain = cv::imread((root / "plain" / "left" / "000000.png").string());
  const cv::Mat arm = cv::imread((root / "arm" / "left" / "000000.png").string());
  ASSERT_FALSE(plain.empty());
  ASSERT_FALSE(arm.empty());
  // The forearm lies below the upright hand: the image differs there, not above the wrist.
  cv::Mat diff;
  cv::absdiff(plain, arm, diff);
  cv::cvtColor(diff, diff, cv::COLOR_BGR2GRAY);
  const HandState first = makeMotion("transitions", model, 3, o.seed)[0].state;
  const int wristRow =
      static_cast<int>(defaultSyntheticCamera().project(kLeft, {model.keypoints(first)[0]})[0].y);
  // (The hand's own shading may move by a grey level where the ray march met the arm's cone
  // on its way: only real differences count.)
  EXPECT_GT(cv::countNonZero(diff(cv::Rect(0, wristRow + 10, 640, 480 - wristRow - 10)) > 8), 3000);
  EXPECT_LT(cv::countNonZero(diff(cv::Rect(0, 0, 640, wristRow - 40)) > 8), 20);
  // The wrist bends over time: a later frame's forearm points elsewhere.
  const Keypoints kp = model.keypoints(transitionsPose());
  const Segment f0 = forearmSegment(kp, Forearm{}, 1.0, 0), f20 = forearmSegment(kp, Forearm{}, 1.0, 20);
  EXPECT_GT((f0.b - f20.b).norm(), 30.0);
  EXPECT_LT((f0.a - f20.a).norm(), 5.0);  // it starts 4 mm inside the wrist
}

}  // namespace
