// The shape of a model segment (round cone), the per-camera z-buffer of paper IV.C and the
// collision cue of IV.D.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "handtrack/model/collision.hpp"
#include "handtrack/model/hand_model.hpp"
#include "handtrack/synth/motion.hpp"
#include "handtrack/rating/rating_backend.hpp"
#include "handtrack/model/round_cone.hpp"
#include "handtrack/common/errors.hpp"
#include "handtrack/rating/z_buffer.hpp"

using namespace handtrack;

namespace {

// ---- round cones ----

float dist2D(const RoundCone2D& c, float x, float y) {
  float t = 0;
  return roundConeDistance2D(c, x, y, t);
}

// Signed distance to the convex hull of two discs through its support function
// h(n) = max(n.a + ra, n.b + rb): sdf(p) = max over unit n of (n.p - h(n)). This holds
// inside and outside a convex set, and shares nothing with the code under test.
double supportSdf(double ax, double ay, double ra, double bx, double by, double rb, double px,
                  double py) {
  auto f = [&](double th) {
    const double nx = std::cos(th), ny = std::sin(th);
    return nx * px + ny * py - std::max(nx * ax + ny * ay + ra, nx * bx + ny * by + rb);
  };
  // Its maximum may sit on a kink (where the two discs' terms cross), so a coarse scan is
  // refined by a fine one around the best angle.
  constexpr int kCoarse = 4000, kFine = 4000;
  const double step = 2.0 * std::numbers::pi / kCoarse;
  double best = -std::numeric_limits<double>::infinity(), bestTh = 0;
  for (int k = 0; k < kCoarse; ++k) {
    const double v = f(k * step);
    if (v > best) best = v, bestTh = k * step;
  }
  for (int k = -kFine; k <= kFine; ++k) best = std::max(best, f(bestTh + k * step / kFine));
  return best;
}

// ---- z-buffer scenes ----

PinholeView testView() {
  PinholeView v;
  v.fx = v.fy = 262.5;
  v.cx = 159.75;
  v.cy = 119.75;
  v.width = 320;
  v.height = 240;
  return v;
}

constexpr int kW = 320, kH = 240;
constexpr int kPalm = 0;
constexpr int kFinger = fingerSegment(0, 0);
constexpr int kFinger2 = fingerSegment(0, 1);
constexpr int kTip = fingerSegment(0, 2);
constexpr int kHidden = fingerSegment(2, 1);

// Every segment behind the camera, so that a test places only the ones it needs.
Segments emptyScene() {
  Segments s;
  for (Segment& g : s) g = {{0, 0, -100}, {0, 10, -100}, 5, 5, kPartPalm};
  return s;
}

Segment seg(Eigen::Vector3d a, Eigen::Vector3d b, double ra, double rb) {
  return {a, b, ra, rb, kPartPalm};
}

// A wide "palm" standing upright 52 cm away and a finger lying across it 45 cm away.
Segment palmSegment() { return seg({0, -40, 520}, {0, 40, 520}, 30, 30); }
Segment fingerAcross() { return seg({-50, 0, 450}, {50, 0, 450}, 8, 8); }

ZBuffer rasterised(const Segments& s, const ZBufferParams& p = {}) {
  ZBuffer zb;
  rasterise(projectSegments(s, testView()), kW, kH, p, zb);
  return zb;
}

bool inRoi(const ZBuffer& z, int x, int y) { return z.roi.contains({x, y}); }
uint8_t labelAt(const ZBuffer& z, int x, int y) {
  return inRoi(z, x, y) ? z.label(y - z.roi.y, x - z.roi.x) : uint8_t(kNothing);
}
uint8_t segmentAt(const ZBuffer& z, int x, int y) {
  return inRoi(z, x, y) ? z.segment(y - z.roi.y, x - z.roi.x) : kNoSegment;
}
float depthAt(const ZBuffer& z, int x, int y) {
  return inRoi(z, x, y) ? z.depth(y - z.roi.y, x - z.roi.x)
                        : std::numeric_limits<float>::infinity();
}
bool covered(const ZBuffer& z, int x, int y) { return segmentAt(z, x, y) != kNoSegment; }

constexpr int kDx[4] = {-1, 1, 0, 0};
constexpr int kDy[4] = {0, 0, -1, 1};

// Does (x, y) have a 4-neighbour inside the image that is not covered?
bool nextToBackground(const ZBuffer& z, int x, int y) {
  for (int k = 0; k < 4; ++k) {
    const int nx = x + kDx[k], ny = y + kDy[k];
    if (nx < 0 || ny < 0 || nx >= kW || ny >= kH) continue;
    if (!covered(z, nx, ny)) return true;
  }
  return false;
}

bool nextToSegment(const ZBuffer& z, int x, int y, int s) {
  for (int k = 0; k < 4; ++k)
    if (segmentAt(z, x + kDx[k], y + kDy[k]) == s) return true;
  return false;
}

// Joined by a joint in the HandModel's layout (palm cones 0-3, thumb 4-6, finger f at
// 7 + 3 f + k): the test's own statement of which boundaries are never a contour.
bool joinedOracle(int i, int j) {
  auto chain = [](int q) { return q < 4 ? -1 : q < 7 ? 0 : 1 + (q - 7) / 3; };
  auto level = [](int q) { return q < 4 ? 0 : q < 7 ? q - 3 : (q - 7) % 3 + 1; };
  if (i == j || (chain(i) == -1 && chain(j) == -1)) return true;
  if (chain(i) == -1) return level(j) == 1;
  if (chain(j) == -1) return level(i) == 1;
  return chain(i) == chain(j) && std::abs(level(i) - level(j)) == 1;
}

float centreDepth(const ProjectedSegment& q) { return 0.5f * (q.za + q.zb); }

// The z-buffer's contract, checked pixel by pixel over the whole image: a pixel is covered
// exactly where some segment in front of the camera has it inside its outline (to 1e-3 px:
// spans are cut in closed form); the segment seen there is, of those, the one whose centre
// is nearest (painter's order: equal depths, the higher index); its depth is that centre
// depth; labels are edge exactly next to an uncovered pixel inside the image or next to a
// segment not joined to it whose centre lies more than the depth gap away, area elsewhere.
void expectConsistent(const Segments& s, const ZBuffer& z, const ZBufferParams& p = {}) {
  const ProjectedSegments proj = projectSegments(s, testView());
  EXPECT_EQ(z.roi & cv::Rect(0, 0, kW, kH), z.roi) << "roi leaves the image";
  constexpr float kTol = 1e-3f;
  int mismatches = 0;
  auto fail = [&](const std::string& what, int x, int y) {
    if (++mismatches < 5) ADD_FAILURE() << what << " at " << x << "," << y;
  };
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      bool strict = false, loose = false;
      for (const ProjectedSegment& q : proj) {
        if (!q.inFront) continue;
        const float d = dist2D(q.shape, float(x), float(y));
        strict = strict || d <= -kTol;
        loose = loose || d <= kTol;
      }
      const bool cov = covered(z, x, y);
      if ((strict && !cov) || (cov && !loose)) {
        fail("coverage " + std::to_string(cov), x, y);
        continue;
      }
      if (!cov) {
        if (labelAt(z, x, y) != kNothing || std::isfinite(depthAt(z, x, y))) fail("uncovered pixel labelled", x, y);
        continue;
      }
      const int seen = segmentAt(z, x, y);
      const ProjectedSegment& q = proj[seen];
      if (!q.inFront || dist2D(q.shape, float(x), float(y)) > kTol) fail("seen segment not there", x, y);
      for (int o = 0; o < kNumSegments; ++o) {
        if (o == seen || !proj[o].inFront || dist2D(proj[o].shape, float(x), float(y)) > -kTol) continue;
        const float zo = centreDepth(proj[o]), zs = centreDepth(q);
        if (zo < zs || (zo == zs && o > seen)) fail("a nearer segment " + std::to_string(o) + " is hidden", x, y);
      }
      if (depthAt(z, x, y) != centreDepth(q)) fail("depth", x, y);
      bool edge = nextToBackground(z, x, y);
      for (int k = 0; k < 4 && !edge; ++k) {
        const int nx = x + kDx[k], ny = y + kDy[k];
        if (nx < 0 || ny < 0 || nx >= kW || ny >= kH || !covered(z, nx, ny)) continue;
        const int t = segmentAt(z, nx, ny);
        edge = !joinedOracle(seen, t) && std::fabs(centreDepth(proj[t]) - centreDepth(q)) > p.edgeDepthGapMm;
      }
      if (labelAt(z, x, y) != (edge ? kEdge : kArea)) fail("label " + std::to_string(labelAt(z, x, y)), x, y);
    }
  }
  EXPECT_EQ(mismatches, 0);
}

int countSegment(const ZBuffer& z, int s) {
  int n = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) n += segmentAt(z, x, y) == s;
  return n;
}

// Cue images with some structure, for comparing CueSums.
ViewCues patternCues() {
  ViewCues c;
  c.view = testView();
  c.skin.create(kH, kW);
  c.edge.create(kH, kW);
  cv::RNG rng(7);
  rng.fill(c.skin, cv::RNG::UNIFORM, 0, 2);
  rng.fill(c.edge, cv::RNG::UNIFORM, 0, 256);
  c.skinPixels = cv::countNonZero(c.skin);
  c.maxIntensity = 255;
  return c;
}

bool sameBuffer(const ZBuffer& a, const ZBuffer& b) {
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      if (labelAt(a, x, y) != labelAt(b, x, y) || segmentAt(a, x, y) != segmentAt(b, x, y))
        return false;
      const float da = depthAt(a, x, y), db = depthAt(b, x, y);
      if (!(da == db)) return false;
    }
  return true;
}

// ---- collision ----

Eigen::Vector3d pointOn(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double s) {
  return a + s * (b - a);
}

double segmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                       const Eigen::Vector3d& q0, const Eigen::Vector3d& q1) {
  double s = -1, t = -1;
  closestSegmentParams(p0, p1, q0, q1, s, t);
  EXPECT_GE(s, 0.0);
  EXPECT_LE(s, 1.0);
  EXPECT_GE(t, 0.0);
  EXPECT_LE(t, 1.0);
  return (pointOn(p0, p1, s) - pointOn(q0, q1, t)).norm();
}

// Finger segments spread far apart, so that a test brings together only those it wants.
Segments farApartFingers() {
  Segments s;
  for (size_t i = 0; i < s.size(); ++i) {
    const double x = 1000.0 * static_cast<double>(i);
    s[i] = {{x, 0, 500}, {x, 50, 500}, 10, 10, kPartPalm};
  }
  return s;
}

HandState abducted(const HandModel& m, double indexAbd, double middleAbd) {
  HandState s = m.openHand({0, 0, 500});
  s[kIndexAbd] = indexAbd;
  s[kMiddleAbd] = middleAbd;
  return s;
}

}  // namespace

// ======================= RoundCone =======================

TEST(RoundCone, Distance2DKnownValues) {
  // a = (0, 0) r 10, b = (100, 0) r 5: the side lines have slope sin = 5 / 100.
  const RoundCone2D c = makeRoundCone2D(0, 0, 10, 100, 0, 5);
  ASSERT_FALSE(c.degenerate);
  const double sinA = 0.05, cosA = std::sqrt(1 - sinA * sinA);
  float t = -1;
  // On the axis, halfway: distance to the side line through the axis point.
  EXPECT_NEAR(roundConeDistance2D(c, 50, 0, t), -(10 - 50 * sinA), 1e-4);
  EXPECT_NEAR(t, 0.5, 1e-6);
  // At the centres of the end circles.
  EXPECT_NEAR(roundConeDistance2D(c, 0, 0, t), -10, 1e-4);
  EXPECT_NEAR(t, 0.0, 1e-6);
  EXPECT_NEAR(roundConeDistance2D(c, 100, 0, t), -5, 1e-4);
  EXPECT_NEAR(t, 1.0, 1e-6);
  // Beside the middle, either side: distance to the side line n.p = ra.
  for (const float side : {+1.f, -1.f}) {
    EXPECT_NEAR(roundConeDistance2D(c, 50, side * 20, t), 50 * sinA + 20 * cosA - 10, 1e-4);
    EXPECT_NEAR(t, 0.5, 1e-6);
    EXPECT_NEAR(roundConeDistance2D(c, 30, side * 3, t), 30 * sinA + 3 * cosA - 10, 1e-4);
  }
  // Beyond each cap, on the axis and off it: distance to that circle.
  EXPECT_NEAR(roundConeDistance2D(c, -25, 0, t), 15, 1e-4);
  EXPECT_NEAR(t, 0.0, 1e-6);
  EXPECT_NEAR(roundConeDistance2D(c, -6, -8, t), 0, 1e-4);  // on the circle
  EXPECT_NEAR(roundConeDistance2D(c, 112, 0, t), 7, 1e-4);
  EXPECT_NEAR(t, 1.0, 1e-6);
  EXPECT_NEAR(roundConeDistance2D(c, 100 + 6, 8, t), 5, 1e-4);
  // Inside near a cap, where the cap circle is nearer than the side line.
  EXPECT_NEAR(roundConeDistance2D(c, -4, 0, t), -6, 1e-4);
  // On the side line itself.
  EXPECT_NEAR(roundConeDistance2D(c, float(10 * sinA + 40 * cosA), float(10 * cosA - 40 * sinA), t),
              0.0, 1e-4);
}

TEST(RoundCone, Distance2DMatchesSupportFunctionOracle) {
  struct Cone { float ax, ay, ra, bx, by, rb; };
  const Cone cones[] = {{10, 20, 12, 80, 50, 4},     // tapering, oblique
                        {0, 0, 3, 0, -60, 9},         // widening, vertical
                        {-30, 5, 7, 30, 5, 7},        // cylinder
                        {0, 0, 20, 12, 9, 6}};        // short, strongly tapered
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-80, 120);
  for (const Cone& k : cones) {
    const RoundCone2D c = makeRoundCone2D(k.ax, k.ay, k.ra, k.bx, k.by, k.rb);
    ASSERT_FALSE(c.degenerate);
    int inside = 0;
    for (int i = 0; i < 300; ++i) {
      const double x = u(rng), y = u(rng);
      const double expect = supportSdf(k.ax, k.ay, k.ra, k.bx, k.by, k.rb, x, y);
      EXPECT_NEAR(dist2D(c, float(x), float(y)), expect, 1e-4)
          << "cone (" << k.ax << "," << k.ay << "," << k.ra << ")-(" << k.bx << "," << k.by
          << "," << k.rb << ") at " << x << "," << y;
      inside += expect < 0;
    }
    EXPECT_GT(inside, 3);  // the sample reaches the inside too
  }
}

TEST(RoundCone, DegenerateIsTheLargerCircle) {
  // Circle b inside circle a.
  const RoundCone2D c = makeRoundCone2D(0, 0, 20, 5, 0, 5);
  EXPECT_TRUE(c.degenerate);
  float t = -1;
  EXPECT_NEAR(roundConeDistance2D(c, 30, 0, t), 10, 1e-4);
  EXPECT_EQ(t, 0.f);
  EXPECT_NEAR(roundConeDistance2D(c, 0, -25, t), 5, 1e-4);
  EXPECT_NEAR(roundConeDistance2D(c, 0, 0, t), -20, 1e-4);
  // Circle a inside circle b: the shape is circle b.
  const RoundCone2D d = makeRoundCone2D(5, 0, 5, 0, 0, 20);
  EXPECT_TRUE(d.degenerate);
  EXPECT_NEAR(roundConeDistance2D(d, 30, 0, t), 10, 1e-4);
  EXPECT_NEAR(roundConeDistance2D(d, -20, 0, t), 0, 1e-4);
  // Coincident centres.
  const RoundCone2D e = makeRoundCone2D(3, 4, 2, 3, 4, 6);
  EXPECT_TRUE(e.degenerate);
  EXPECT_NEAR(roundConeDistance2D(e, 3, 14, t), 4, 1e-4);

  // The same in 3D.
  const Eigen::Vector3d a(0, 0, 0), b(5, 0, 0);
  EXPECT_NEAR(roundConeDistance3D({30, 0, 0}, a, b, 20, 5), 10, 1e-9);
  EXPECT_NEAR(roundConeDistance3D({0, 0, -25}, a, b, 20, 5), 5, 1e-9);
  EXPECT_NEAR(roundConeDistance3D({30, 0, 0}, b, a, 5, 20), 10, 1e-9);
  EXPECT_NEAR(roundConeDistance3D({0, 30, 0}, a, a, 2, 6), 24, 1e-9);
}

TEST(RoundCone, Distance3DKnownValues) {
  const Eigen::Vector3d a(10, -5, 400), b(10, -5, 500);  // along z, length 100
  const double ra = 10, rb = 5, sinA = 0.05, cosA = std::sqrt(1 - sinA * sinA);
  EXPECT_NEAR(roundConeDistance3D({10, -5, 450}, a, b, ra, rb), -(10 - 50 * sinA), 1e-9);
  EXPECT_NEAR(roundConeDistance3D({10, -5, 375}, a, b, ra, rb), 15, 1e-9);
  EXPECT_NEAR(roundConeDistance3D({10, -5, 512}, a, b, ra, rb), 7, 1e-9);
  // Beside the middle, all around the axis: rotational symmetry.
  for (int k = 0; k < 12; ++k) {
    const double th = k * std::numbers::pi / 6;
    const Eigen::Vector3d p(10 + 20 * std::cos(th), -5 + 20 * std::sin(th), 450);
    EXPECT_NEAR(roundConeDistance3D(p, a, b, ra, rb), 50 * sinA + 20 * cosA - 10, 1e-9) << k;
  }
  // Beyond a cap, off the axis.
  EXPECT_NEAR(roundConeDistance3D({10, -5 + 6, 400 - 8}, a, b, ra, rb), 0, 1e-9);
  EXPECT_NEAR(roundConeDistance3D({10 + 6, -5, 500 + 8}, a, b, ra, rb), 5, 1e-9);
}

TEST(RoundCone, Distance2DAgreesWith3DInAPlaneThroughTheAxis) {
  const Eigen::Vector3d a(12, -30, 410), b(-25, 40, 470);
  const double ra = 9.5, rb = 6.2;
  const Eigen::Vector3d e = (b - a).normalized();
  // Two different planes through the axis.
  const Eigen::Vector3d w1 = e.cross(Eigen::Vector3d::UnitX()).normalized();
  const Eigen::Vector3d w2 = Eigen::AngleAxisd(1.1, e) * w1;
  const double len = (b - a).norm();
  // In the plane the 2D cone sits rotated and shifted, so the test does not depend on the
  // 2D frame either.
  const double rot = 0.7, ox = 33, oy = -12;
  auto to2D = [&](double u, double v) {
    return Eigen::Vector2d(ox + std::cos(rot) * u - std::sin(rot) * v,
                           oy + std::sin(rot) * u + std::cos(rot) * v);
  };
  const Eigen::Vector2d a2 = to2D(0, 0), b2 = to2D(len, 0);
  const RoundCone2D c = makeRoundCone2D(float(a2.x()), float(a2.y()), float(ra), float(b2.x()),
                                        float(b2.y()), float(rb));
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uu(-30, len + 30), vv(-25, 25);
  for (int i = 0; i < 400; ++i) {
    const double u = uu(rng), v = vv(rng);
    const Eigen::Vector2d p2 = to2D(u, v);
    const double d2 = dist2D(c, float(p2.x()), float(p2.y()));
    for (const Eigen::Vector3d& w : {w1, w2}) {
      const double d3 = roundConeDistance3D(a + u * e + v * w, a, b, ra, rb);
      EXPECT_NEAR(d2, d3, 2e-3) << "u=" << u << " v=" << v;
    }
  }
}

// ======================= ZBuffer =======================

TEST(ZBuffer, ProjectsSegmentsThroughThePinhole) {
  Segments s = emptyScene();
  s[kFinger] = seg({-50, 20, 450}, {50, -10, 500}, 8, 6);
  const PinholeView v = testView();
  const ProjectedSegments p = projectSegments(s, v);
  const ProjectedSegment& q = p[kFinger];
  EXPECT_TRUE(q.inFront);
  EXPECT_NEAR(q.shape.ax, 262.5 * -50 / 450 + 159.75, 1e-3);
  EXPECT_NEAR(q.shape.ay, 262.5 * 20 / 450 + 119.75, 1e-3);
  EXPECT_NEAR(q.shape.ra, 262.5 * 8 / 450, 1e-4);
  EXPECT_NEAR(q.shape.bx, 262.5 * 50 / 500 + 159.75, 1e-3);
  EXPECT_NEAR(q.shape.by, 262.5 * -10 / 500 + 119.75, 1e-3);
  EXPECT_NEAR(q.shape.rb, 262.5 * 6 / 500, 1e-4);
  EXPECT_FLOAT_EQ(q.za, 450.f);
  EXPECT_FLOAT_EQ(q.zb, 500.f);
  EXPECT_FLOAT_EQ(q.ra, 8.f);
  EXPECT_FLOAT_EQ(q.rb, 6.f);
  EXPECT_FALSE(p[kPalm].inFront);

  // A view placed elsewhere: X_view = R X + t.
  PinholeView moved = v;
  moved.R = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  moved.t = {-90, 0, 0};
  const ProjectedSegments pm = projectSegments(s, moved);
  const ProjectedSegment& m = pm[kFinger];
  const Eigen::Vector3d av = moved.R * s[kFinger].a + moved.t;
  EXPECT_NEAR(m.shape.ax, 262.5 * av.x() / av.z() + 159.75, 1e-3);
  EXPECT_NEAR(m.za, av.z(), 1e-3);
}

TEST(ZBuffer, SilhouetteIsEdgeInteriorIsArea) {
  Segments s = emptyScene();
  s[kFinger] = seg({-40, -30, 420}, {35, 25, 480}, 9, 6);  // tapered, oblique in depth
  const ZBuffer z = rasterised(s);
  expectConsistent(s, z);
  int edges = 0, areas = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      if (!covered(z, x, y)) continue;
      EXPECT_EQ(segmentAt(z, x, y), kFinger);
      if (nextToBackground(z, x, y)) {
        EXPECT_EQ(labelAt(z, x, y), kEdge) << x << "," << y;
        ++edges;
      } else {
        EXPECT_EQ(labelAt(z, x, y), kArea) << x << "," << y;
        ++areas;
      }
    }
  }
  EXPECT_GT(edges, 100);
  EXPECT_GT(areas, 3 * edges);
  // The axis midpoint is deep inside.
  const ProjectedSegment q = projectSegments(s, testView())[kFinger];
  const int mx = int(std::lround(0.5 * (q.shape.ax + q.shape.bx)));
  const int my = int(std::lround(0.5 * (q.shape.ay + q.shape.by)));
  EXPECT_EQ(labelAt(z, mx, my), kArea);
  // Its depth: the centre of the axis, the painter's sort key.
  EXPECT_FLOAT_EQ(depthAt(z, mx, my), 450.f);
}

TEST(ZBuffer, FingerInFrontOfPalmOwnsItsOutline) {
  Segments palmOnly = emptyScene(), fingerOnly = emptyScene(), both = emptyScene();
  palmOnly[kPalm] = both[kPalm] = palmSegment();
  fingerOnly[kFinger] = both[kFinger] = fingerAcross();
  const ZBuffer p = rasterised(palmOnly), f = rasterised(fingerOnly), z = rasterised(both);
  expectConsistent(both, z);
  int fingerPixels = 0, palmEdgesHidden = 0, palmLeft = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      if (covered(f, x, y)) {
        // Inside the finger's outline every pixel is the finger's, at the finger's depth.
        EXPECT_EQ(segmentAt(z, x, y), kFinger) << x << "," << y;
        EXPECT_EQ(depthAt(z, x, y), depthAt(f, x, y)) << x << "," << y;
        ++fingerPixels;
        if (labelAt(p, x, y) == kEdge) ++palmEdgesHidden;
      } else if (covered(p, x, y)) {
        EXPECT_EQ(segmentAt(z, x, y), kPalm) << x << "," << y;
        EXPECT_EQ(depthAt(z, x, y), depthAt(p, x, y)) << x << "," << y;
        ++palmLeft;
      } else {
        EXPECT_FALSE(covered(z, x, y)) << x << "," << y;
      }
    }
  }
  // The finger crosses the palm's outline on both sides: those palm edges are gone.
  EXPECT_GT(palmEdgesHidden, 10);
  EXPECT_EQ(countSegment(z, kFinger), fingerPixels);
  EXPECT_EQ(countSegment(z, kPalm), palmLeft);
  EXPECT_LT(palmLeft, countSegment(p, kPalm));

  // Drawing order does not matter: the same scene with the indices swapped.
  Segments swapped = emptyScene();
  swapped[kPalm] = fingerAcross();
  swapped[kFinger] = palmSegment();
  const ZBuffer w = rasterised(swapped);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      ASSERT_EQ(labelAt(w, x, y), labelAt(z, x, y)) << x << "," << y;
      const uint8_t sz = segmentAt(z, x, y);
      ASSERT_EQ(segmentAt(w, x, y), sz == kPalm ? kFinger : sz == kFinger ? kPalm : sz);
    }
}

TEST(ZBuffer, OccludingContourOverThePalmIsEdge) {
  // A fingertip (not joined to the palm) lying across it.
  Segments both = emptyScene();
  both[kPalm] = palmSegment();
  both[kTip] = fingerAcross();
  const ZBuffer z = rasterised(both);
  int contour = 0, palmSide = 0, fingerInterior = 0;
  for (int y = 0; y < kH; ++y) {
    for (int x = 0; x < kW; ++x) {
      const uint8_t s = segmentAt(z, x, y);
      if (s == kTip && nextToSegment(z, x, y, kPalm)) {
        // 70 mm between the centres.
        EXPECT_EQ(labelAt(z, x, y), kEdge) << x << "," << y;
        ++contour;
      } else if (s == kPalm && nextToSegment(z, x, y, kTip)) {
        EXPECT_EQ(labelAt(z, x, y), kEdge) << x << "," << y;
        ++palmSide;
      } else if (s == kTip && !nextToBackground(z, x, y)) {
        EXPECT_EQ(labelAt(z, x, y), kArea) << x << "," << y;
        ++fingerInterior;
      }
    }
  }
  EXPECT_GT(contour, 50);  // both long sides of the finger over the palm
  EXPECT_GT(palmSide, 50);
  EXPECT_GT(fingerInterior, 100);

  // With a depth gap larger than the distance between the surfaces, the contour is no edge.
  ZBufferParams wide;
  wide.edgeDepthGapMm = 200.f;
  const ZBuffer n = rasterised(both, wide);
  expectConsistent(both, n, wide);
  int nowArea = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      if (segmentAt(n, x, y) == kTip && nextToSegment(n, x, y, kPalm) &&
          !nextToBackground(n, x, y)) {
        EXPECT_EQ(labelAt(n, x, y), kArea) << x << "," << y;
        ++nowArea;
      }
  EXPECT_GT(nowArea, 50);

  // The proximal phalanx is joined to the palm: where it crosses the palm, no contour, at
  // whatever depth (the joint's two sides are one surface).
  Segments proximal = emptyScene();
  proximal[kPalm] = palmSegment();
  proximal[kFinger] = fingerAcross();
  const ZBuffer j = rasterised(proximal);
  expectConsistent(proximal, j);
  int jointArea = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      if (segmentAt(j, x, y) == kFinger && nextToSegment(j, x, y, kPalm) && !nextToBackground(j, x, y)) {
        EXPECT_EQ(labelAt(j, x, y), kArea) << x << "," << y;
        ++jointArea;
      }
  EXPECT_GT(jointArea, 50);
}

TEST(ZBuffer, JointBetweenSegmentsOfOneDepthDrawsNoEdge) {
  // Two collinear segments meeting at a joint, against one segment of the same extent.
  Segments two = emptyScene(), one = emptyScene();
  two[kFinger] = seg({-50, 0, 450}, {0, 0, 450}, 8, 8);
  two[kFinger2] = seg({0, 0, 450}, {50, 0, 450}, 8, 8);
  one[kFinger] = seg({-50, 0, 450}, {50, 0, 450}, 8, 8);
  const ZBuffer z2 = rasterised(two), z1 = rasterised(one);
  expectConsistent(two, z2);
  int differ = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) differ += labelAt(z2, x, y) != labelAt(z1, x, y);
  EXPECT_EQ(differ, 0);
  EXPECT_GT(countSegment(z2, kFinger), 200);
  EXPECT_GT(countSegment(z2, kFinger2), 200);
  // Across the joint column (x = cx) the inside of the finger is area.
  const int jx = 160, cy = 120;
  for (int y = cy - 2; y <= cy + 2; ++y) EXPECT_EQ(labelAt(z2, jx, y), kArea) << y;
  for (int x = jx - 3; x <= jx + 3; ++x) EXPECT_EQ(labelAt(z2, x, cy), kArea) << x;

  // A bent joint (a flexed finger seen from the front, 30 degrees) and a tapering one.
  Segments bent = emptyScene();
  bent[kFinger] = seg({0, -60, 450}, {0, 0, 450}, 9, 8.5);
  bent[kFinger2] = seg({0, 0, 450}, {0, 45 * std::cos(0.5), 450 + 45 * std::sin(0.5)}, 8.5, 7.5);
  const ZBuffer zb = rasterised(bent);
  expectConsistent(bent, zb);
  int jointPixels = 0;
  for (int y = 110; y <= 130; ++y)
    for (int x = 150; x <= 170; ++x) {
      if (!covered(zb, x, y) || nextToBackground(zb, x, y)) continue;
      EXPECT_EQ(labelAt(zb, x, y), kArea) << x << "," << y;
      ++jointPixels;
    }
  EXPECT_GT(jointPixels, 50);
}

TEST(ZBuffer, FullyHiddenSegmentContributesNothing) {
  Segments with = emptyScene(), without = emptyScene(), alone = emptyScene();
  with[kPalm] = without[kPalm] = seg({-30, 0, 400}, {30, 0, 400}, 40, 40);
  with[kHidden] = alone[kHidden] = seg({-10, 0, 600}, {10, 0, 600}, 5, 5);
  const ZBuffer zw = rasterised(with), zo = rasterised(without), za = rasterised(alone);
  expectConsistent(with, zw);
  EXPECT_GT(countSegment(za, kHidden), 20);  // visible on its own
  EXPECT_EQ(countSegment(zw, kHidden), 0);
  EXPECT_TRUE(sameBuffer(zw, zo));

  const ViewCues cues = patternCues();
  ReferenceBackend backend(HandModel::defaultModel(), RatingParams{});
  ZBuffer scratch;
  const CueSums sw = backend.rateView(with, cues, scratch);
  const CueSums so = backend.rateView(without, cues, scratch);
  EXPECT_EQ(sw, so);
  EXPECT_GT(sw.areaPixels, 1000u);
  EXPECT_GT(sw.skinHits, 0u);
  EXPECT_LT(sw.skinHits, sw.areaPixels);
  EXPECT_GT(sw.edgePixels, 100u);
  EXPECT_GT(sw.edgeEnergy, 0u);
  // The hidden segment alone does give sums, so the comparison above is not vacuous.
  EXPECT_GT(backend.rateView(alone, cues, scratch).areaPixels, 20u);
}

TEST(ZBuffer, CueSumsCountTheLabelledPixels) {
  Segments s = emptyScene();
  s[kPalm] = palmSegment();
  s[kFinger] = fingerAcross();
  const ViewCues cues = patternCues();
  ReferenceBackend backend(HandModel::defaultModel(), RatingParams{});
  ZBuffer z;
  const CueSums sums = backend.rateView(s, cues, z);
  CueSums expect;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const uint8_t l = labelAt(z, x, y);
      if (l == kNothing) continue;
      ++expect.areaPixels;
      expect.skinHits += cues.skin(y, x) ? 1u : 0u;
      if (l == kEdge) {
        ++expect.edgePixels;
        expect.edgeEnergy += uint32_t(cues.edge(y, x)) * cues.edge(y, x);
      }
    }
  EXPECT_EQ(sums, expect);
  EXPECT_GT(expect.edgePixels, 200u);
}

TEST(ZBuffer, SegmentBehindTheCameraIsSkipped) {
  // Nothing in front of the camera: an empty buffer.
  const ZBuffer e = rasterised(emptyScene());
  EXPECT_TRUE(e.roi.empty());
  EXPECT_EQ(countSegment(e, kPalm), 0);

  // Behind the camera, where a naive projection would land inside the image (x/z flips).
  Segments behind = emptyScene();
  behind[kFinger] = seg({-40, -20, -450}, {40, 20, -400}, 10, 10);
  const ProjectedSegments pb = projectSegments(behind, testView());
  EXPECT_FALSE(pb[kFinger].inFront);
  const ZBuffer zb = rasterised(behind);
  EXPECT_TRUE(zb.roi.empty());
  // Straddling the camera plane: one end in front, one behind.
  Segments straddle = emptyScene();
  straddle[kFinger] = seg({0, 0, 300}, {0, 20, -300}, 10, 10);
  EXPECT_FALSE(projectSegments(straddle, testView())[kFinger].inFront);
  EXPECT_TRUE(rasterised(straddle).roi.empty());

  // Adding such a segment to a scene changes nothing.
  Segments scene = emptyScene();
  scene[kPalm] = palmSegment();
  Segments plus = scene;
  plus[kFinger] = behind[kFinger];
  plus[kFinger2] = straddle[kFinger];
  EXPECT_TRUE(sameBuffer(rasterised(scene), rasterised(plus)));
}

TEST(ZBuffer, ClipsAtTheImageBorder) {
  // A finger from x = -60 px to x = +60 px across the left border, at the centre row.
  Segments s = emptyScene();
  const double z = 450, X0 = (-60 - 159.75) * z / 262.5, X1 = (60 - 159.75) * z / 262.5;
  s[kFinger] = seg({X0, 0, z}, {X1, 0, z}, 8, 8);
  const ZBuffer zb = rasterised(s);
  expectConsistent(s, zb);
  EXPECT_EQ(zb.roi.x, 0);
  EXPECT_GT(zb.roi.width, 60);
  // Along the image border the finger goes on: its pixels there are area, except where its
  // own silhouette (top and bottom) meets the border.
  int borderArea = 0;
  for (int y = 0; y < kH; ++y) {
    if (!covered(zb, 0, y)) continue;
    if (nextToBackground(zb, 0, y)) {
      EXPECT_EQ(labelAt(zb, 0, y), kEdge) << y;
    } else {
      EXPECT_EQ(labelAt(zb, 0, y), kArea) << y;
      ++borderArea;
    }
  }
  EXPECT_GE(borderArea, 5);  // about 2 r = 9 px high
  EXPECT_EQ(labelAt(zb, 0, 120), kArea);

  // The same at the bottom-right corner.
  Segments c = emptyScene();
  const double Xc = (330 - 159.75) * z / 262.5, Yc = (250 - 119.75) * z / 262.5;
  c[kFinger] = seg({Xc - 60, Yc - 40, z}, {Xc, Yc, z}, 15, 15);
  const ZBuffer zc = rasterised(c);
  expectConsistent(c, zc);
  EXPECT_EQ(zc.roi.x + zc.roi.width, kW);
  EXPECT_EQ(zc.roi.y + zc.roi.height, kH);
  EXPECT_EQ(labelAt(zc, kW - 1, kH - 1), kArea);

  // Entirely outside the image: nothing.
  Segments out = emptyScene();
  out[kFinger] = seg({-600, 0, z}, {-500, 0, z}, 8, 8);
  EXPECT_TRUE(rasterised(out).roi.empty());
}

TEST(ZBuffer, ReusedBufferHoldsNoStalePixels) {
  Segments big = emptyScene(), small = emptyScene();
  big[kPalm] = seg({-60, -40, 400}, {60, 40, 400}, 40, 40);
  small[kFinger] = seg({30, 30, 500}, {50, 40, 500}, 6, 6);
  ZBuffer reused;
  rasterise(projectSegments(big, testView()), kW, kH, {}, reused);
  rasterise(projectSegments(small, testView()), kW, kH, {}, reused);
  EXPECT_TRUE(sameBuffer(reused, rasterised(small)));
  EXPECT_EQ(countSegment(reused, kPalm), 0);
  expectConsistent(small, reused);
}

// The open hand 45 cm away, tilted so that fingers overlap the palm and each other.
HandState tiltedOpenHand(const HandModel& m) {
  HandState pose = m.openHand({10, 60, 450});
  pose[kRx] = 0.3;
  pose[kRy] = -0.45;
  return pose;
}

TEST(ZBuffer, HandModelBufferIsConsistent) {
  // The real model in several postures: the contract holds pixel by pixel, the fingers of
  // the open hand are seen, and a fist hides what lies behind its curled fingers.
  const HandModel m = HandModel::defaultModel();
  const HandState pose = tiltedOpenHand(m);
  for (int p = 1; p <= kNumPostures; ++p) {
    const Segments s = m.segments(posture(m, p, pose));
    const ZBuffer z = rasterised(s);
    expectConsistent(s, z);
    for (int f = 0; f < kNumFingers; ++f) EXPECT_GT(countSegment(z, fingerSegment(f, 2)) +
                                                        countSegment(z, fingerSegment(f, 0)),
                                                    0)
        << "posture " << p << " finger " << f;
  }
  const Segments open = m.segments(posture(m, 1, pose));
  const ZBuffer zo = rasterised(open);
  for (int f = 0; f < kNumFingers; ++f)
    for (int k = 0; k < 3; ++k) EXPECT_GT(countSegment(zo, fingerSegment(f, k)), 10) << f << k;
}

TEST(ZBuffer, LatticeRatesEveryStepthRowWithNeighboursAStepAway) {
  // Row steps 2 and 4 against the full buffer: the same painting; lattice rows (y % step ==
  // 0) labelled by the same rules with their vertical neighbours a step away; other rows not
  // rated.
  const HandModel m = HandModel::defaultModel();
  const HandState pose = tiltedOpenHand(m);
  for (int p = 1; p <= kNumPostures; ++p) {
    const Segments s = m.segments(posture(m, p, pose));
    const ProjectedSegments proj = projectSegments(s, testView());
    const ZBuffer full = rasterised(s);
    for (int step : {2, 4}) {
      SCOPED_TRACE("posture " + std::to_string(p) + " step " + std::to_string(step));
      ZBufferParams lp;
      lp.rowStep = step;
      const ZBuffer z = rasterised(s, lp);
      int mismatches = 0, rated = 0;
      for (int y = 0; y < kH; ++y)
        for (int x = 0; x < kW; ++x) {
          uint8_t want = kNothing;
          const int seen = segmentAt(full, x, y);
          if (y % step == 0 && seen != kNoSegment) {
            bool edge = false;
            const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - step, y + step};
            for (int k = 0; k < 4 && !edge; ++k) {
              if (nx[k] < 0 || ny[k] < 0 || nx[k] >= kW || ny[k] >= kH) continue;
              const int t = segmentAt(full, nx[k], ny[k]);
              edge = t == kNoSegment || (!joinedOracle(seen, t) &&
                                         std::fabs(centreDepth(proj[t]) - centreDepth(proj[seen])) > lp.edgeDepthGapMm);
            }
            want = edge ? kEdge : kArea;
            ++rated;
          }
          if (segmentAt(z, x, y) != seen || labelAt(z, x, y) != want) {
            if (++mismatches < 5) ADD_FAILURE() << "at " << x << "," << y;
          }
        }
      EXPECT_EQ(mismatches, 0);
      EXPECT_GT(rated, 500);
    }
  }
  ZBufferParams bad;
  bad.rowStep = 3;
  EXPECT_THROW(rasterised(m.segments(pose), bad), handtrack::Error);
}

// ======================= Collision =======================

TEST(Collision, ClosestSegmentParamsCrossing) {
  double s = -1, t = -1;
  closestSegmentParams({-1, 0, 0}, {1, 0, 0}, {0, -1, 1}, {0, 1, 1}, s, t);
  EXPECT_NEAR(s, 0.5, 1e-12);
  EXPECT_NEAR(t, 0.5, 1e-12);
  closestSegmentParams({0, 0, 0}, {4, 0, 0}, {1, -1, 2}, {1, 3, 2}, s, t);
  EXPECT_NEAR(s, 0.25, 1e-12);
  EXPECT_NEAR(t, 0.25, 1e-12);
  EXPECT_NEAR(segmentDistance({0, 0, 0}, {4, 0, 0}, {1, -1, 2}, {1, 3, 2}), 2.0, 1e-12);
  // Lines cross, but beyond the end of the second segment: t clamps, s follows.
  closestSegmentParams({0, 0, 0}, {10, 0, 0}, {5, 2, 1}, {5, 10, 1}, s, t);
  EXPECT_NEAR(t, 0.0, 1e-12);
  EXPECT_NEAR(s, 0.5, 1e-12);
  // ... and beyond the end of the first.
  closestSegmentParams({0, 0, 0}, {10, 0, 0}, {14, -5, 3}, {14, 5, 3}, s, t);
  EXPECT_NEAR(s, 1.0, 1e-12);
  EXPECT_NEAR(t, 0.5, 1e-12);
  EXPECT_NEAR(segmentDistance({0, 0, 0}, {10, 0, 0}, {14, -5, 3}, {14, 5, 3}), 5.0, 1e-12);
}

TEST(Collision, ClosestSegmentParamsParallelAndEndToEnd) {
  // Parallel, overlapping: any pair at the same x; the distance is the lines' distance.
  EXPECT_NEAR(segmentDistance({0, 0, 0}, {10, 0, 0}, {2, 5, 0}, {12, 5, 0}), 5.0, 1e-12);
  EXPECT_NEAR(segmentDistance({0, 0, 0}, {10, 0, 0}, {12, 5, 0}, {2, 5, 0}), 5.0, 1e-12);
  // Parallel, not overlapping: end to end.
  double s = -1, t = -1;
  closestSegmentParams({0, 0, 0}, {10, 0, 0}, {15, 3, 0}, {25, 3, 0}, s, t);
  EXPECT_NEAR(s, 1.0, 1e-12);
  EXPECT_NEAR(t, 0.0, 1e-12);
  closestSegmentParams({0, 0, 0}, {10, 0, 0}, {-5, 3, 0}, {-15, 3, 0}, s, t);
  EXPECT_NEAR(s, 0.0, 1e-12);
  EXPECT_NEAR(t, 0.0, 1e-12);
  // Touching end to end at an angle, and collinear with a gap.
  closestSegmentParams({0, 0, 0}, {10, 0, 0}, {10, 0, 0}, {20, 5, 0}, s, t);
  EXPECT_NEAR(s, 1.0, 1e-12);
  EXPECT_NEAR(t, 0.0, 1e-12);
  closestSegmentParams({0, 0, 0}, {10, 0, 0}, {20, 0, 0}, {12, 0, 0}, s, t);
  EXPECT_NEAR(s, 1.0, 1e-12);
  EXPECT_NEAR(t, 1.0, 1e-12);
  // A degenerate segment (a point).
  closestSegmentParams({5, 3, 0}, {5, 3, 0}, {0, 0, 0}, {10, 0, 0}, s, t);
  EXPECT_NEAR(t, 0.5, 1e-12);
  EXPECT_NEAR(segmentDistance({5, 3, 0}, {5, 3, 0}, {0, 0, 0}, {10, 0, 0}), 3.0, 1e-12);
}

TEST(Collision, ClosestSegmentParamsMatchBruteForce) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-20, 20);
  auto r3 = [&] { return Eigen::Vector3d(u(rng), u(rng), u(rng)); };
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p0 = r3(), p1 = r3(), q0 = r3();
    // Every fourth pair nearly parallel.
    const Eigen::Vector3d q1 = i % 4 == 0 ? q0 + (p1 - p0) * 0.7 + 1e-7 * r3() : r3();
    const double d = segmentDistance(p0, p1, q0, q1);
    double best = std::numeric_limits<double>::infinity();
    constexpr int kN = 200;
    for (int a = 0; a <= kN; ++a)
      for (int b = 0; b <= kN; ++b)
        best = std::min(best, (pointOn(p0, p1, double(a) / kN) - pointOn(q0, q1, double(b) / kN)).norm());
    EXPECT_LE(d, best + 1e-9) << i;
    EXPECT_GE(d, best - 0.3) << i;  // the grid is 0.1-0.35 mm coarse
  }
}

TEST(Collision, PenetrationOfHandMadeFingers) {
  const CollisionParams p;  // tolerance 1.5 mm, scale 10 mm
  Segments s = farApartFingers();
  EXPECT_EQ(fingerPenetrationMm(s, p), 0.0);
  EXPECT_EQ(collisionCue(s, p), 1.0);
  // Index and middle proximal phalanges 15 mm apart, radii 10 + 10: 5 mm overlap, 3.5 counted.
  s[fingerSegment(0, 0)] = {{0, 0, 500}, {0, 50, 500}, 10, 10, fingerPart(0)};
  s[fingerSegment(1, 0)] = {{15, 0, 500}, {15, 50, 500}, 10, 10, fingerPart(1)};
  EXPECT_NEAR(fingerPenetrationMm(s, p), 3.5, 1e-9);
  EXPECT_NEAR(collisionCue(s, p), 1.0 - 3.5 / 10.0, 1e-9);
  // Radii interpolated along the axes. End to end: the distal tip (radius 4) and the start
  // of a segment of radius 6, sqrt(18) mm apart.
  Segments taper = farApartFingers();
  taper[fingerSegment(2, 2)] = {{0, 0, 500}, {0, 50, 500}, 12, 4, fingerPart(2)};
  taper[fingerSegment(3, 1)] = {{3, 53, 500}, {20, 80, 500}, 6, 6, fingerPart(3)};
  EXPECT_NEAR(fingerPenetrationMm(taper, p), 10 - std::sqrt(18.0) - 1.5, 1e-9);
  // Across the middle of the tapered one (radius 8 there), 5 mm from its axis.
  taper[fingerSegment(3, 1)] = {{5, 25, 500}, {30, 25, 500}, 6, 6, fingerPart(3)};
  EXPECT_NEAR(fingerPenetrationMm(taper, p), 8 + 6 - 5 - 1.5, 1e-9);
  // Just touching (within the tolerance) is no collision.
  taper[fingerSegment(3, 1)] = {{13, 25, 500}, {30, 25, 500}, 6, 6, fingerPart(3)};
  EXPECT_EQ(fingerPenetrationMm(taper, p), 0.0);
  EXPECT_EQ(collisionCue(taper, p), 1.0);
  // Overlaps within one finger, and with the palm or thumb, are not collisions.
  Segments same = farApartFingers();
  same[fingerSegment(1, 0)] = {{0, 0, 500}, {0, 50, 500}, 10, 10, fingerPart(1)};
  same[fingerSegment(1, 1)] = {{5, 0, 500}, {5, 50, 500}, 10, 10, fingerPart(1)};
  same[0] = {{0, 0, 500}, {0, 50, 500}, 10, 10, kPartPalm};
  same[5] = {{2, 0, 500}, {2, 50, 500}, 10, 10, kPartThumb};
  EXPECT_EQ(fingerPenetrationMm(same, p), 0.0);
  // Deep overlap: the cue bottoms out at 0.
  s[fingerSegment(1, 0)].a.x() = s[fingerSegment(1, 0)].b.x() = 2;
  EXPECT_GT(fingerPenetrationMm(s, p), 10.0);
  EXPECT_EQ(collisionCue(s, p), 0.0);
}

// The sum over every pair of segments of different fingers, none skipped.
double penetrationOfEveryPair(const Segments& segs, const CollisionParams& p) {
  double total = 0.0;
  for (int f = 0; f < kNumFingers; ++f)
    for (int g = f + 1; g < kNumFingers; ++g)
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
          const Segment& u = segs[static_cast<size_t>(fingerSegment(f, i))];
          const Segment& v = segs[static_cast<size_t>(fingerSegment(g, j))];
          double s = 0, t = 0;
          closestSegmentParams(u.a, u.b, v.a, v.b, s, t);
          const double d = (pointOn(u.a, u.b, s) - pointOn(v.a, v.b, t)).norm();
          total += std::max(0.0, u.ra + s * (u.rb - u.ra) + v.ra + t * (v.rb - v.ra) - d - p.toleranceMm);
        }
  return total;
}

TEST(Collision, SkippingFarPairsKeepsTheSumExactly) {
  // Random finger postures, splayed into one another often, at three tolerances: the pairs
  // fingerPenetrationMm leaves out must all have been zero.
  const HandModel m = HandModel::defaultModel();
  const JointLimits& lim = m.limits();
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int colliding = 0;
  for (int k = 0; k < 300; ++k) {
    HandState s = m.openHand({0, 0, 450});
    for (int d = 6; d < kStateDim; ++d) s[d] = lim.lo[d] + u(rng) * (lim.hi[d] - lim.lo[d]);
    for (const float tol : {-2.f, 0.f, 1.5f}) {
      CollisionParams p;
      p.toleranceMm = tol;
      const Segments segs = m.segments(s);
      const double full = penetrationOfEveryPair(segs, p);
      ASSERT_EQ(fingerPenetrationMm(segs, p), full) << k << " tolerance " << tol;
      colliding += full > 0.0;
    }
  }
  EXPECT_GT(colliding, 100);  // the postures do collide, so the skipping was put to the test
}

TEST(Collision, OpenHandAndPosturesAreFree) {
  const HandModel m = HandModel::defaultModel();
  const CollisionParams p;
  EXPECT_EQ(collisionCue(m.segments(m.openHand({0, 0, 500})), p), 1.0);
  EXPECT_EQ(fingerPenetrationMm(m.segments(m.openHand({0, 0, 500})), p), 0.0);
  HandState pose = m.openHand({10, 70, 450});
  pose[kRx] = 0.3;
  pose[kRy] = -0.45;
  pose[kRz] = 0.1;
  for (int k = 1; k <= kNumPostures; ++k)
    EXPECT_EQ(collisionCue(m.segments(posture(m, k, pose)), p), 1.0) << "posture " << k;
  // The cue does not depend on where the hand is or how it is turned.
  const Segments bad = m.segments(abducted(m, -0.1, 0.1));
  HandState moved = abducted(m, -0.1, 0.1);
  moved.head<6>() << 80, -40, 900, 0.5, 1.2, -0.7;
  EXPECT_NEAR(collisionCue(m.segments(moved), p), collisionCue(bad, p), 1e-9);
}

TEST(Collision, AbductedFingersCollideMoreWithMoreOverlap) {
  const HandModel m = HandModel::defaultModel();
  const CollisionParams p;
  // The brief's example: index abducted away from the thumb, middle toward it.
  EXPECT_LT(collisionCue(m.segments(abducted(m, -0.35, 0.3)), p), 1.0);
  EXPECT_GT(fingerPenetrationMm(m.segments(abducted(m, -0.35, 0.3)), p), 0.0);
  // Bringing the two fingers together step by step: penetration grows, the cue falls.
  double lastPen = -1, lastCue = 2;
  int falling = 0;
  for (int k = 0; k <= 12; ++k) {
    const double a = 0.01 * k;
    const Segments s = m.segments(abducted(m, -a, a));
    const double pen = fingerPenetrationMm(s, p), cue = collisionCue(s, p);
    EXPECT_GE(pen, lastPen) << a;
    EXPECT_LE(cue, lastCue) << a;
    if (cue < lastCue && cue < 1.0) ++falling;
    if (lastPen > 0) {
      EXPECT_GT(pen, lastPen) << a;
    }
    if (lastCue < 1.0 && lastCue > 0.0) {
      EXPECT_LT(cue, lastCue) << a;
    }
    lastPen = pen;
    lastCue = cue;
  }
  EXPECT_GE(falling, 3);  // the cue passes through values strictly between 0 and 1
  EXPECT_LT(lastCue, 1.0);
  // Abducting toward the neighbour on the far side frees them again.
  EXPECT_EQ(collisionCue(m.segments(abducted(m, 0.3, -0.1)), p), 1.0);
}
