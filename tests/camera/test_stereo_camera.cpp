#include "handtrack/camera/stereo_camera.hpp"

#include <gtest/gtest.h>

#include "temp_dir.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <initializer_list>
#include <random>
#include <set>
#include <string>

#include "handtrack/common/errors.hpp"

namespace {

using handtrack::kLeft;
using handtrack::kRight;
using handtrack::StereoCamera;
namespace fs = std::filesystem;

const std::string kData = HANDTRACK_TEST_DATA_DIR;
const std::string kStbCalib = kData + "/stb_b1counting_frame0/calib.yml";
const std::string kGen46 = kData + "/opencv_stereo_calib/generated_by_stereo_calib_4.6.0";
const std::string kIntr46 = kGen46 + "/intrinsics.yml";
const std::string kExtr46 = kGen46 + "/extrinsics.yml";
const std::string kIntrOld = kData + "/opencv_stereo_calib/intrinsics.yml";

using TempDir = handtrack::testing::TempDir;

// Runs fn, expects a handtrack::Error (nothing else) whose message holds every part.
void expectError(const std::function<void()>& fn, std::initializer_list<std::string> parts) {
  try {
    fn();
    ADD_FAILURE() << "no exception thrown";
  } catch (const handtrack::Error& e) {
    const std::string msg = e.what();
    for (const std::string& p : parts)
      EXPECT_NE(msg.find(p), std::string::npos) << "message '" << msg << "' lacks '" << p << "'";
    EXPECT_EQ(msg.find('\n'), std::string::npos) << "message spans lines: " << msg;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
  }
}

// The fields of a project calibration file; tests break one and write it.
struct CalibFile {
  int width = 640, height = 480;
  cv::Mat M1 = (cv::Mat_<double>(3, 3) << 800, 0, 320, 0, 801, 240, 0, 0, 1);
  cv::Mat D1 = (cv::Mat_<double>(1, 5) << -0.1, 0.01, 0.001, -0.002, 0.0);
  cv::Mat M2 = (cv::Mat_<double>(3, 3) << 805, 0, 322, 0, 806, 238, 0, 0, 1);
  cv::Mat D2 = (cv::Mat_<double>(1, 4) << -0.12, 0.02, 0.0, 0.001);
  cv::Mat R = cv::Mat::eye(3, 3, CV_64F);
  cv::Mat T = (cv::Mat_<double>(3, 1) << -100, 0.5, 1);
  std::set<std::string> omit;

  void write(const std::string& path) const {
    cv::FileStorage f(path, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    ASSERT_TRUE(f.isOpened());
    if (!omit.count("image_width")) f << "image_width" << width;
    if (!omit.count("image_height")) f << "image_height" << height;
    const std::pair<const char*, const cv::Mat*> mats[] = {
        {"M1", &M1}, {"D1", &D1}, {"M2", &M2}, {"D2", &D2}, {"R", &R}, {"T", &T}};
    for (const auto& [key, m] : mats)
      if (!omit.count(key)) f << key << *m;
  }
};

cv::Mat readFileMatrix(const std::string& path, const std::string& key) {
  cv::FileStorage f(path, cv::FileStorage::READ);
  cv::Mat m;
  f[key] >> m;
  return m;
}

StereoCamera loadGen46() {
  return StereoCamera::loadStereoCalibPair(kIntr46, kExtr46, 25.0, cv::Size(640, 480));
}

void expectSameCamera(const StereoCamera& a, const StereoCamera& b, double tol) {
  EXPECT_EQ(a.imageSize(), b.imageSize());
  for (int v : {kLeft, kRight}) {
    const auto& ia = a.intrinsics(v);
    const auto& ib = b.intrinsics(v);
    EXPECT_LE(cv::norm(ia.K, ib.K, cv::NORM_INF), tol) << "view " << v;
    ASSERT_EQ(ia.distortion.rows, ib.distortion.rows) << "view " << v;
    ASSERT_EQ(ia.distortion.cols, ib.distortion.cols) << "view " << v;
    EXPECT_EQ(ib.distortion.type(), CV_64F);
    if (!ia.distortion.empty()) {
      EXPECT_LE(cv::norm(ia.distortion, ib.distortion, cv::NORM_INF), tol) << "view " << v;
    }
  }
  EXPECT_LE(cv::norm(a.R(), b.R(), cv::NORM_INF), tol);
  EXPECT_LE(cv::norm(a.T(), b.T(), cv::NORM_INF), tol);
}

// Random points 0.4..1.5 m ahead of the left camera, within about +-20 degrees.
std::vector<Eigen::Vector3d> randomPointsAhead(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> z(400, 1500), xy(-0.35, 0.35);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i) {
    const double d = z(rng);
    pts.emplace_back(xy(rng) * d, xy(rng) * d, d);
  }
  return pts;
}

std::vector<cv::Point3d> toCv(const std::vector<Eigen::Vector3d>& pts) {
  std::vector<cv::Point3d> out;
  for (const auto& p : pts) out.emplace_back(p.x(), p.y(), p.z());
  return out;
}

// ---------------------------------------------------------------------------------------------

TEST(StereoCameraLoad, StbCalibFile) {
  const StereoCamera cam = StereoCamera::load(kStbCalib);
  EXPECT_EQ(cam.imageSize(), cv::Size(640, 480));
  for (int v : {kLeft, kRight}) {
    const auto& in = cam.intrinsics(v);
    EXPECT_NEAR(in.K(0, 0), 822.79041, 1e-9);
    EXPECT_NEAR(in.K(1, 1), 822.79041, 1e-9);
    EXPECT_NEAR(in.K(0, 2), 318.47345, 1e-9);
    EXPECT_NEAR(in.K(1, 2), 250.31296, 1e-9);
    EXPECT_EQ(in.distortion.type(), CV_64F);
    EXPECT_EQ(in.distortion.rows, 1);
    EXPECT_EQ(in.distortion.cols, 5);
  }
  EXPECT_NEAR(cam.baselineMm(), 120.054, 1e-9);
  EXPECT_NEAR(cam.T()[0], -120.054, 1e-9);
  EXPECT_EQ(cam.R(), cv::Matx33d::eye());
}

TEST(StereoCameraLoad, AcceptsNx1DistortionAnd1x3T) {
  TempDir tmp;
  CalibFile c;
  c.D1 = c.D1.t();  // 5x1
  c.T = c.T.t();    // 1x3
  c.write(tmp.file("calib.yml"));
  const StereoCamera cam = StereoCamera::load(tmp.file("calib.yml"));
  EXPECT_EQ(cam.intrinsics(kLeft).distortion.rows, 1);
  EXPECT_EQ(cam.intrinsics(kLeft).distortion.cols, 5);
  EXPECT_DOUBLE_EQ(cam.intrinsics(kLeft).distortion.at<double>(0, 3), -0.002);
  EXPECT_EQ(cam.T(), cv::Vec3d(-100, 0.5, 1));
}

TEST(StereoCameraSave, RoundTripReproducesAllValues) {
  TempDir tmp;
  const StereoCamera a = loadGen46();
  a.save(tmp.file("a.yml"));
  expectSameCamera(a, StereoCamera::load(tmp.file("a.yml")), 1e-12);

  // No distortion on the left, 4 coefficients given as a 4x1 float on the right.
  handtrack::CameraIntrinsics l, r;
  l.K = cv::Matx33d(700.125, 0, 330.5, 0, 701.25, 250.75, 0, 0, 1);
  r.K = cv::Matx33d(702.5, 0, 310.25, 0, 703.0625, 245.5, 0, 0, 1);
  r.distortion = (cv::Mat_<float>(4, 1) << -0.25f, 0.125f, 0.0f, 0.0625f);
  cv::Matx33d R;
  cv::Rodrigues(cv::Vec3d(0.01, -0.02, 0.003), R);
  const StereoCamera b =
      StereoCamera::fromParts({800, 600}, l, r, R, cv::Vec3d(-60.123456789, 1.5, -0.25));
  EXPECT_EQ(b.intrinsics(kRight).distortion.rows, 1);
  EXPECT_EQ(b.intrinsics(kRight).distortion.cols, 4);
  EXPECT_EQ(b.intrinsics(kRight).distortion.type(), CV_64F);
  b.save(tmp.file("b.yml"));
  const StereoCamera b2 = StereoCamera::load(tmp.file("b.yml"));
  expectSameCamera(b, b2, 1e-12);
  EXPECT_TRUE(b2.intrinsics(kLeft).distortion.empty());

  const std::string nowhere = tmp.file("no_such_dir/c.yml");
  expectError([&] { a.save(nowhere); }, {nowhere, "cannot be written"});
}

TEST(StereoCameraStereoCalib, Generated46PairScalesTToMm) {
  const StereoCamera cam = loadGen46();
  const cv::Mat T = readFileMatrix(kExtr46, "T");
  const cv::Mat R = readFileMatrix(kExtr46, "R");
  const cv::Mat M2 = readFileMatrix(kIntr46, "M2");
  const cv::Mat D1 = readFileMatrix(kIntr46, "D1");
  ASSERT_EQ(T.total(), 3u);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(cam.T()[i], 25.0 * T.at<double>(i));
  EXPECT_NEAR(cam.baselineMm(), 25.0 * 3.34303, 1e-3);
  EXPECT_LE(cv::norm(cv::Mat(cam.R()), R, cv::NORM_INF), 0.0);
  EXPECT_LE(cv::norm(cv::Mat(cam.intrinsics(kRight).K), M2, cv::NORM_INF), 0.0);
  EXPECT_EQ(cam.imageSize(), cv::Size(640, 480));
  for (int v : {kLeft, kRight}) {
    EXPECT_EQ(cam.intrinsics(v).distortion.rows, 1);
    EXPECT_EQ(cam.intrinsics(v).distortion.cols, 14);
  }
  EXPECT_LE(cv::norm(cam.intrinsics(kLeft).distortion, D1, cv::NORM_INF), 0.0);
}

TEST(StereoCameraStereoCalib, OldFiveValueIntrinsicsWith46Extrinsics) {
  const StereoCamera cam =
      StereoCamera::loadStereoCalibPair(kIntrOld, kExtr46, 25.0, cv::Size(640, 480));
  for (int v : {kLeft, kRight}) {
    EXPECT_EQ(cam.intrinsics(v).distortion.rows, 1);
    EXPECT_EQ(cam.intrinsics(v).distortion.cols, 5);
  }
  EXPECT_DOUBLE_EQ(cam.intrinsics(kLeft).distortion.at<double>(0, 0), 2.9589439552724328e-01);
  EXPECT_DOUBLE_EQ(cam.intrinsics(kRight).K(0, 2), 3.3455744527912015e+02);
  EXPECT_DOUBLE_EQ(cam.T()[0], 25.0 * -3.3427086947086422e+00);
}

TEST(StereoCameraProject, MatchesProjectPointsBothViews) {
  const StereoCamera cam = loadGen46();
  const auto world = randomPointsAhead(300, 7);
  cv::Vec3d rvecRight;
  cv::Rodrigues(cam.R(), rvecRight);
  const cv::Vec3d rvec[2] = {{0, 0, 0}, rvecRight};
  const cv::Vec3d tvec[2] = {{0, 0, 0}, cam.T()};
  for (int v : {kLeft, kRight}) {
    const auto got = cam.project(v, world);
    std::vector<cv::Point2d> want;
    cv::projectPoints(toCv(world), rvec[v], tvec[v], cam.intrinsics(v).K,
                      cam.intrinsics(v).distortion, want);
    ASSERT_EQ(got.size(), world.size());
    double maxErr = 0;
    for (size_t i = 0; i < got.size(); ++i) {
      ASSERT_TRUE(std::isfinite(got[i].x) && std::isfinite(got[i].y)) << i;
      maxErr = std::max(maxErr, cv::norm(got[i] - want[i]));
    }
    EXPECT_LE(maxErr, 1e-9) << "view " << v;
  }
  // The distortion must be applied: a pinhole projection differs by pixels near the border.
  const std::vector<Eigen::Vector3d> edge = {{300, 200, 600}};
  const auto p = cam.project(kLeft, edge);
  const auto& K = cam.intrinsics(kLeft).K;
  EXPECT_GT(std::abs(p[0].x - (K(0, 0) * 0.5 + K(0, 2))), 5.0);
}

TEST(StereoCameraProject, PointsBehindCameraAreNaN) {
  const StereoCamera cam = loadGen46();
  const std::vector<Eigen::Vector3d> world = {
      {10, 20, 500}, {0, 0, -100}, {0, 0, 0}, {-30, 5, 800}};
  const auto p = cam.project(kLeft, world);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_TRUE(std::isfinite(p[0].x));
  EXPECT_TRUE(std::isnan(p[1].x) && std::isnan(p[1].y));
  EXPECT_TRUE(std::isnan(p[2].x) && std::isnan(p[2].y));
  const auto single = cam.project(kLeft, {world[3]});
  EXPECT_NEAR(p[3].x, single[0].x, 1e-12);  // order kept around the skipped points
  EXPECT_NEAR(p[3].y, single[0].y, 1e-12);

  // In front of the left camera, behind a right camera turned round by 180 degrees.
  handtrack::CameraIntrinsics in;
  in.K = cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1);
  const cv::Matx33d turned(-1, 0, 0, 0, 1, 0, 0, 0, -1);
  const StereoCamera odd = StereoCamera::fromParts({640, 480}, in, in, turned, {0, 0, 0});
  const auto q = odd.project(kRight, {{0, 0, 500}});
  EXPECT_TRUE(std::isnan(q[0].x));
  EXPECT_TRUE(std::isfinite(odd.project(kLeft, {{0, 0, 500}})[0].x));
  EXPECT_THROW(odd.project(2, {{0, 0, 500}}), handtrack::Error);
}

TEST(StereoCameraResolution, PinholeViewMatchesFullResWithPixelCentreConvention) {
  const StereoCamera cam = StereoCamera::load(kStbCalib);  // zero distortion
  const auto world = randomPointsAhead(50, 11);
  for (cv::Size proc : {cv::Size(320, 240), cv::Size(400, 240)}) {
    const double sx = proc.width / 640.0, sy = proc.height / 480.0;
    const StereoCamera small = cam.atResolution(proc);
    EXPECT_EQ(small.imageSize(), proc);
    for (int v : {kLeft, kRight}) {
      const handtrack::PinholeView pv = cam.pinholeView(v, proc);
      EXPECT_EQ(pv.width, proc.width);
      EXPECT_EQ(pv.height, proc.height);
      EXPECT_DOUBLE_EQ(pv.fx, 822.79041 * sx);
      EXPECT_DOUBLE_EQ(pv.cx, (318.47345 + 0.5) * sx - 0.5);
      EXPECT_DOUBLE_EQ(pv.cy, (250.31296 + 0.5) * sy - 0.5);
      const auto full = cam.project(v, world);
      const auto viaSmall = small.project(v, world);
      for (size_t i = 0; i < world.size(); ++i) {
        const Eigen::Vector3d c = pv.R * world[i] + pv.t;
        const cv::Point2d q(pv.fx * c.x() / c.z() + pv.cx, pv.fy * c.y() / c.z() + pv.cy);
        const cv::Point2d want((full[i].x + 0.5) * sx - 0.5, (full[i].y + 0.5) * sy - 0.5);
        EXPECT_NEAR(q.x, want.x, 1e-9);
        EXPECT_NEAR(q.y, want.y, 1e-9);
        EXPECT_NEAR(viaSmall[i].x, want.x, 1e-9);
        EXPECT_NEAR(viaSmall[i].y, want.y, 1e-9);
      }
    }
  }
  // The right view carries the extrinsics, the left one is the world frame.
  const auto pl = cam.pinholeView(kLeft, {320, 240});
  const auto pr = cam.pinholeView(kRight, {320, 240});
  EXPECT_TRUE(pl.R.isIdentity(0) && pl.t.isZero(0));
  EXPECT_DOUBLE_EQ(pr.t.x(), -120.054);
}

TEST(StereoCameraResolution, AtResolutionKeepsDistortionAndExtrinsics) {
  const StereoCamera cam = loadGen46();
  const StereoCamera same = cam.atResolution(cam.imageSize());
  expectSameCamera(cam, same, 1e-12);
  const StereoCamera small = cam.atResolution({320, 240});
  EXPECT_LE(cv::norm(small.intrinsics(kRight).distortion, cam.intrinsics(kRight).distortion,
                     cv::NORM_INF),
            0.0);
  EXPECT_EQ(small.R(), cam.R());
  EXPECT_EQ(small.T(), cam.T());
  EXPECT_THROW(cam.atResolution({0, 240}), handtrack::Error);
}

// Where the undistorted processing pixel (u, v) of `view` lies in the distorted full frame.
cv::Point2d distortedSource(const StereoCamera& cam, int view, cv::Size proc, double u,
                            double v) {
  const handtrack::PinholeView pv = cam.pinholeView(view, proc);
  const std::vector<cv::Point3d> ray = {{(u - pv.cx) / pv.fx, (v - pv.cy) / pv.fy, 1.0}};
  std::vector<cv::Point2d> px;
  cv::projectPoints(ray, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cam.intrinsics(view).K,
                    cam.intrinsics(view).distortion, px);
  return px[0];
}

TEST(StereoCameraUndistort, MapsPointWhereTheRayLandsWithDistortion) {
  const StereoCamera cam = loadGen46();
  const cv::Size proc(320, 240);
  for (int v : {kLeft, kRight}) {
    cv::Mat map1, map2;
    cam.undistortMaps(v, proc, map1, map2);
    ASSERT_EQ(map1.type(), CV_16SC2);
    ASSERT_EQ(map1.size(), proc);
    ASSERT_EQ(map2.size(), proc);
    cv::Mat exact;  // map1 + the 1/32-pixel fraction in map2, as float coordinates
    cv::convertMaps(map1, map2, exact, cv::noArray(), CV_32FC2);
    double maxErr = 0, maxShift = 0;
    for (int y = 0; y < proc.height; y += 17)
      for (int x = 0; x < proc.width; x += 23) {
        const cv::Point2d want = distortedSource(cam, v, proc, x, y);
        const cv::Vec2f got = exact.at<cv::Vec2f>(y, x);
        maxErr = std::max(maxErr, cv::norm(cv::Point2d(got[0], got[1]) - want));
        // Without distortion the source would be the pixel-centre rescaling.
        const cv::Point2d plain((x + 0.5) * 2 - 0.5, (y + 0.5) * 2 - 0.5);
        maxShift = std::max(maxShift, cv::norm(plain - want));
      }
    EXPECT_LE(maxErr, 0.05) << "view " << v;
    EXPECT_GT(maxShift, 5.0) << "view " << v << ": calibration should distort visibly";
  }
}

TEST(StereoCameraUndistort, RemapSamplesTheDistortedFrame) {
  // Full-resolution frames whose values are their own x and y: after remap each processing
  // pixel holds the distorted position it was taken from.
  const StereoCamera cam = loadGen46();
  const cv::Size full = cam.imageSize(), proc(320, 240);
  cv::Mat fx(full, CV_32F), fy(full, CV_32F);
  for (int y = 0; y < full.height; ++y)
    for (int x = 0; x < full.width; ++x) {
      fx.at<float>(y, x) = static_cast<float>(x);
      fy.at<float>(y, x) = static_cast<float>(y);
    }
  for (int v : {kLeft, kRight}) {
    cv::Mat map1, map2, ox, oy;
    cam.undistortMaps(v, proc, map1, map2);
    cv::remap(fx, ox, map1, map2, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    cv::remap(fy, oy, map1, map2, cv::INTER_LINEAR, cv::BORDER_REPLICATE);
    ASSERT_EQ(ox.size(), proc);
    int checked = 0;
    for (int y = 0; y < proc.height; y += 7)
      for (int x = 0; x < proc.width; x += 9) {
        const cv::Point2d want = distortedSource(cam, v, proc, x, y);
        if (want.x < 1 || want.y < 1 || want.x > full.width - 2 || want.y > full.height - 2)
          continue;
        EXPECT_NEAR(ox.at<float>(y, x), want.x, 0.1) << x << "," << y;
        EXPECT_NEAR(oy.at<float>(y, x), want.y, 0.1) << x << "," << y;
        ++checked;
      }
    EXPECT_GT(checked, 1000);
  }
}

// --- bad input ------------------------------------------------------------------------------

TEST(StereoCameraErrors, MissingFile) {
  TempDir tmp;
  const std::string path = tmp.file("nope.yml");
  expectError([&] { StereoCamera::load(path); }, {path, "not found"});
  expectError([&] { StereoCamera::loadStereoCalibPair(path, kExtr46, 25, {640, 480}); }, {path});
  expectError([&] { StereoCamera::loadStereoCalibPair(kIntr46, path, 25, {640, 480}); }, {path});
}

TEST(StereoCameraErrors, NotYaml) {
  TempDir tmp;
  const std::string garbage = tmp.file("garbage.yml");
  std::ofstream(garbage) << "\x01\x02 this is not: [a calibration {{";
  expectError([&] { StereoCamera::load(garbage); }, {garbage, "YAML"});
  const std::string broken = tmp.file("broken.yml");
  std::ofstream(broken) << "%YAML:1.0\nM1: [1, 2\n : :\n";
  expectError([&] { StereoCamera::load(broken); }, {broken, "YAML"});
  const std::string empty = tmp.file("empty.yml");
  std::ofstream{empty};
  expectError([&] { StereoCamera::load(empty); }, {empty, "empty"});
  expectError([&] { StereoCamera::load(tmp.file("")); }, {"directory"});
}

TEST(StereoCameraErrors, MissingKey) {
  TempDir tmp;
  for (const std::string key : {"M2", "image_height", "T", "D1"}) {
    CalibFile c;
    c.omit = {key};
    const std::string path = tmp.file("missing_" + key + ".yml");
    c.write(path);
    expectError([&] { StereoCamera::load(path); }, {path, "key '" + key + "'", "missing"});
  }
}

TEST(StereoCameraErrors, WrongShapes) {
  TempDir tmp;
  {
    CalibFile c;
    c.M1 = cv::Mat::eye(3, 4, CV_64F);
    c.write(tmp.file("m1.yml"));
    expectError([&] { StereoCamera::load(tmp.file("m1.yml")); },
                {tmp.file("m1.yml"), "key 'M1'", "3x3", "3x4"});
  }
  {
    CalibFile c;
    c.D1 = cv::Mat::zeros(1, 6, CV_64F);
    c.write(tmp.file("d1.yml"));
    expectError([&] { StereoCamera::load(tmp.file("d1.yml")); },
                {tmp.file("d1.yml"), "key 'D1'", "6"});
  }
  {
    CalibFile c;
    c.D2 = cv::Mat::zeros(2, 4, CV_64F);
    c.write(tmp.file("d2.yml"));
    expectError([&] { StereoCamera::load(tmp.file("d2.yml")); }, {tmp.file("d2.yml"), "key 'D2'"});
  }
  {
    CalibFile c;
    c.T = cv::Mat::zeros(2, 1, CV_64F);
    c.write(tmp.file("t.yml"));
    expectError([&] { StereoCamera::load(tmp.file("t.yml")); }, {tmp.file("t.yml"), "key 'T'"});
  }
  {
    const std::string path = tmp.file("scalar.yml");
    std::ofstream(path) << "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\nM1: 5\n";
    expectError([&] { StereoCamera::load(path); }, {path, "key 'M1'", "matrix"});
  }
  {
    const std::string path = tmp.file("width_text.yml");
    std::ofstream(path) << "%YAML:1.0\n---\nimage_width: wide\nimage_height: 480\n";
    expectError([&] { StereoCamera::load(path); }, {path, "key 'image_width'", "integer"});
  }
}

TEST(StereoCameraErrors, BadValues) {
  TempDir tmp;
  auto check = [&](const std::string& name, const std::function<void(CalibFile&)>& breakIt,
                   const std::string& key) {
    CalibFile c;
    breakIt(c);
    const std::string path = tmp.file(name + ".yml");
    c.write(path);
    SCOPED_TRACE(name);
    expectError([&] { StereoCamera::load(path); }, {path, "key '" + key + "'"});
  };
  check("negative_width", [](CalibFile& c) { c.width = -640; }, "image_width");
  check("zero_height", [](CalibFile& c) { c.height = 0; }, "image_height");
  check("negative_fx", [](CalibFile& c) { c.M1.at<double>(0, 0) = -800; }, "M1");
  check("zero_fy", [](CalibFile& c) { c.M2.at<double>(1, 1) = 0; }, "M2");
  check("pp_outside", [](CalibFile& c) { c.M2.at<double>(0, 2) = 700; }, "M2");
  check("skew", [](CalibFile& c) { c.M1.at<double>(0, 1) = 3; }, "M1");
  check("r_not_ortho", [](CalibFile& c) { c.R.at<double>(0, 0) = 1.01; }, "R");
  check("r_reflection", [](CalibFile& c) { c.R.at<double>(2, 2) = -1; }, "R");
  check("nan_T", [](CalibFile& c) { c.T.at<double>(1) = std::nan(""); }, "T");
  check("inf_D2", [](CalibFile& c) { c.D2.at<double>(0) = INFINITY; }, "D2");
  check("nan_M1", [](CalibFile& c) { c.M1.at<double>(0, 2) = std::nan(""); }, "M1");
}

TEST(StereoCameraErrors, StereoCalibPair) {
  TempDir tmp;
  for (double s : {0.0, -25.0, std::nan("")})
    expectError([&] { StereoCamera::loadStereoCalibPair(kIntr46, kExtr46, s, {640, 480}); },
                {kExtr46, "key 'T'", "square size"});
  expectError([&] { StereoCamera::loadStereoCalibPair(kIntr46, kExtr46, 25, {-640, 480}); },
              {kIntr46, "key 'image_width'"});
  // Principal points (~330, ~240) do not fit a 320x240 image.
  expectError([&] { StereoCamera::loadStereoCalibPair(kIntr46, kExtr46, 25, {320, 240}); },
              {kIntr46, "key 'M1'", "principal point"});
  // Keys are looked up in the file they belong to: swapping the files names the right one.
  expectError([&] { StereoCamera::loadStereoCalibPair(kExtr46, kIntr46, 25, {640, 480}); },
              {kExtr46, "key 'M1'", "missing"});
  const std::string extr = tmp.file("extrinsics.yml");
  {
    cv::FileStorage f(extr, cv::FileStorage::WRITE);
    f << "R" << (cv::Mat_<double>(3, 3) << 1, 0.1, 0, 0, 1, 0, 0, 0, 1);
    f << "T" << cv::Mat(cv::Vec3d(-3, 0, 0));
  }
  expectError([&] { StereoCamera::loadStereoCalibPair(kIntr46, extr, 25, {640, 480}); },
              {extr, "key 'R'", "rotation"});
}

TEST(StereoCameraErrors, FromPartsValidates) {
  handtrack::CameraIntrinsics good;
  good.K = cv::Matx33d(500, 0, 320, 0, 500, 240, 0, 0, 1);
  handtrack::CameraIntrinsics badD = good;
  badD.distortion = cv::Mat::zeros(1, 3, CV_64F);
  expectError([&] { StereoCamera::fromParts({640, 480}, good, badD, cv::Matx33d::eye(), {}); },
              {"<parts>", "key 'D2'"});
  handtrack::CameraIntrinsics badK = good;
  badK.K(0, 0) = 0;
  expectError([&] { StereoCamera::fromParts({640, 480}, badK, good, cv::Matx33d::eye(), {}); },
              {"<parts>", "key 'M1'", "focal"});
  expectError([&] { StereoCamera::fromParts({640, 480}, good, good, cv::Matx33d::eye() * 2, {}); },
              {"<parts>", "key 'R'"});
  EXPECT_NO_THROW(StereoCamera::fromParts({640, 480}, good, good, cv::Matx33d::eye(), {}));
}

}  // namespace
