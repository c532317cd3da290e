// Plots of an evaluation (`handtrack eval --plots`): each DOF against the truth, and the
// per-frame errors, drawn with OpenCV.
#include "eval_detail.hpp"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "handtrack/common/errors.hpp"

namespace handtrack {
namespace eval_detail {
namespace {

struct Range {
  double lo, hi;
};

Range dataRange(const std::vector<PlotSeries>& series, bool xAxis) {
  Range r{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
  for (const auto& s : series)
    for (size_t i = 0; i < std::min(s.x.size(), s.y.size()); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
      const double v = xAxis ? s.x[i] : s.y[i];
      r.lo = std::min(r.lo, v);
      r.hi = std::max(r.hi, v);
    }
  if (r.lo > r.hi) return {0, 1};
  if (r.hi - r.lo < 1e-12) {  // a flat curve still needs a span to draw on
    const double pad = std::abs(r.lo) > 0 ? 0.1 * std::abs(r.lo) : 1.0;
    return {r.lo - pad, r.hi + pad};
  }
  if (!xAxis) {
    const double pad = 0.05 * (r.hi - r.lo);
    return {r.lo - pad, r.hi + pad};
  }
  return r;
}

// A 1, 2 or 5 times a power of ten, giving about `target` ticks over the span.
double niceStep(double span, int target) {
  const double raw = span / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double n = raw / mag;
  return (n < 1.5 ? 1.0 : n < 3.5 ? 2.0 : n < 7.5 ? 5.0 : 10.0) * mag;
}

std::vector<double> ticksOf(const Range& r, double step) {
  std::vector<double> t;
  for (double v = std::ceil(r.lo / step) * step; v <= r.hi + 1e-9 * step; v += step)
    t.push_back(std::abs(v) < 1e-9 * step ? 0.0 : v);  // no "-0.00"
  return t;
}

std::string tickLabel(double v, double step) {
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  return format("%.*f", decimals, v);
}

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
constexpr double kFontScale = 0.4;
const cv::Scalar kBlack(0, 0, 0), kGrid(225, 225, 225), kShade(240, 232, 222),
    kWhite(255, 255, 255);

void putCentred(cv::Mat& img, const std::string& text, cv::Point centreBottom, double scale) {
  int base = 0;
  const cv::Size sz = cv::getTextSize(text, kFont, scale, 1, &base);
  cv::putText(img, text, {centreBottom.x - sz.width / 2, centreBottom.y}, kFont, scale, kBlack,
              1, cv::LINE_AA);
}

struct Mapper {
  cv::Rect plot;
  Range x, y;
  cv::Point operator()(double vx, double vy) const {
    return {plot.x + cvRound((vx - x.lo) / (x.hi - x.lo) * plot.width),
            plot.y + plot.height - cvRound((vy - y.lo) / (y.hi - y.lo) * plot.height)};
  }
};

void drawAxes(cv::Mat& img, const Mapper& m, const PlotAxes& axes) {
  for (const auto& [a, b] : axes.shadedX) {
    const double lo = std::max(a, m.x.lo), hi = std::min(b, m.x.hi);
    if (lo < hi) cv::rectangle(img, cv::Rect(m(lo, m.y.hi), m(hi, m.y.lo)), kShade, cv::FILLED);
  }
  const double xs = niceStep(m.x.hi - m.x.lo, 8), ys = niceStep(m.y.hi - m.y.lo, 5);
  for (double v : ticksOf(m.x, xs)) {
    const cv::Point p = m(v, m.y.lo);
    cv::line(img, {p.x, m.plot.y}, p, kGrid);
    cv::line(img, p, {p.x, p.y + 4}, kBlack);
    putCentred(img, tickLabel(v, xs), {p.x, p.y + 17}, kFontScale);
  }
  for (double v : ticksOf(m.y, ys)) {
    const cv::Point p = m(m.x.lo, v);
    cv::line(img, p, {m.plot.x + m.plot.width, p.y}, kGrid);
    cv::line(img, {p.x - 4, p.y}, p, kBlack);
    int base = 0;
    const std::string label = tickLabel(v, ys);
    const cv::Size sz = cv::getTextSize(label, kFont, kFontScale, 1, &base);
    cv::putText(img, label, {p.x - 7 - sz.width, p.y + sz.height / 2}, kFont, kFontScale,
                kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(img, m.plot, kBlack);
}

void drawCurve(cv::Mat& img, const Mapper& m, const PlotSeries& s) {
  const size_t n = std::min(s.x.size(), s.y.size());
  for (size_t i = 1; i < n; ++i) {
    const bool ok = std::isfinite(s.x[i - 1]) && std::isfinite(s.y[i - 1]) &&
                    std::isfinite(s.x[i]) && std::isfinite(s.y[i]);
    if (ok) cv::line(img, m(s.x[i - 1], s.y[i - 1]), m(s.x[i], s.y[i]), s.colour, 1, cv::LINE_AA);
  }
  if (n == 1 && std::isfinite(s.x[0]) && std::isfinite(s.y[0]))
    cv::circle(img, m(s.x[0], s.y[0]), 2, s.colour, cv::FILLED);
}

void drawLegend(cv::Mat& img, const cv::Rect& plot, const std::vector<PlotSeries>& series) {
  int width = 0, base = 0;
  for (const auto& s : series)
    width = std::max(width, cv::getTextSize(s.label, kFont, kFontScale, 1, &base).width);
  const cv::Rect box(plot.x + plot.width - width - 42, plot.y + 6, width + 36,
                     static_cast<int>(series.size()) * 16 + 6);
  cv::rectangle(img, box, kWhite, cv::FILLED);
  cv::rectangle(img, box, kBlack);
  for (size_t i = 0; i < series.size(); ++i) {
    const int y = box.y + 13 + 16 * static_cast<int>(i);
    cv::line(img, {box.x + 6, y - 4}, {box.x + 26, y - 4}, series[i].colour, 2, cv::LINE_AA);
    cv::putText(img, series[i].label, {box.x + 31, y}, kFont, kFontScale, kBlack, 1, cv::LINE_AA);
  }
}

const cv::Scalar kTruthColour(200, 110, 0), kEstimateColour(0, 0, 220),
    kThirdColour(0, 150, 0), kThresholdColour(150, 150, 150);

void writePng(const std::string& path, const cv::Mat& img) {
  bool ok = false;
  try {
    ok = cv::imwrite(path, img);
  } catch (const cv::Exception& e) {
    throw Error(path + ": cannot write plot: " + e.what());
  }
  if (!ok) throw Error(path + ": cannot write plot");
}

std::vector<std::pair<double, double>> changeIntervals(const EvalReport& r) {
  std::vector<std::pair<double, double>> out;
  for (const auto& e : r.convergence)
    out.emplace_back(e.firstChangeFrame - 0.5, e.lastChangeFrame + 0.5);
  return out;
}

// Truth and estimate of one DOF over the truth frames; missing or lost frames break the curve.
std::vector<PlotSeries> dofSeries(const std::vector<FramePair>& pairs, int dof) {
  PlotSeries truth{"truth", {}, {}, kTruthColour}, est{"estimate", {}, {}, kEstimateColour};
  for (const FramePair& p : pairs) {
    const double x = p.truth->frame;
    truth.x.push_back(x);
    truth.y.push_back(p.truth->state[dof]);
    est.x.push_back(x);
    est.y.push_back(p.estimate != nullptr && p.estimate->valid ? p.estimate->state[dof] : kNaN);
  }
  return {truth, est};
}

PlotSeries frameSeries(const EvalReport& r, const std::string& label, cv::Scalar colour,
                       double FrameError::*value) {
  PlotSeries s{label, {}, {}, colour};
  for (const FrameError& f : r.frames) {
    s.x.push_back(f.frame);
    s.y.push_back(f.*value);
  }
  return s;
}

cv::Mat errorPlot(const EvalReport& r) {
  const int w = 1000, h = 300;
  cv::Mat img(3 * h, w, CV_8UC3, kWhite);
  const auto shade = changeIntervals(r);
  PlotSeries mcp = frameSeries(r, "mean sq. theta_MCP error", kEstimateColour,
                               &FrameError::mcpMseRad2);
  PlotSeries thr{"converge threshold", mcp.x, std::vector<double>(mcp.x.size(),
                                                                  r.options.convergeThresholdRad2),
                 kThresholdColour};
  drawSeries(img, {0, 0, w, h}, {mcp, thr},
             {"Mean squared theta_MCP error (4 fingers)", "frame", "rad^2", shade});
  drawSeries(img, {0, h, w, h},
             {frameSeries(r, "wrist position error", kTruthColour, &FrameError::wristMm)},
             {"Wrist position error", "frame", "mm", shade});
  drawSeries(img, {0, 2 * h, w, h},
             {frameSeries(r, "orientation error", kThirdColour, &FrameError::orientationRad)},
             {"Orientation error (angle of R_est^T R_true)", "frame", "rad", shade});
  return img;
}

}  // namespace

}  // namespace eval_detail

using namespace eval_detail;

void drawSeries(cv::Mat& canvas, const cv::Rect& area, const std::vector<PlotSeries>& series,
                const PlotAxes& axes) {
  const cv::Rect a = area & cv::Rect(0, 0, canvas.cols, canvas.rows);
  if (a.width < 120 || a.height < 100) return;  // no room for axes and labels
  canvas(a).setTo(kWhite);
  const cv::Rect plot(a.x + 64, a.y + 36, a.width - 80, a.height - 76);
  const Mapper m{plot, dataRange(series, true), dataRange(series, false)};
  drawAxes(canvas, m, axes);
  for (const auto& s : series) drawCurve(canvas, m, s);
  drawLegend(canvas, plot, series);
  putCentred(canvas, axes.title, {a.x + a.width / 2, a.y + 16}, 0.5);
  cv::putText(canvas, axes.yLabel, {a.x + 8, plot.y - 8}, kFont, kFontScale, kBlack, 1,
              cv::LINE_AA);
  putCentred(canvas, axes.xLabel, {plot.x + plot.width / 2, a.y + a.height - 6}, kFontScale);
}

void writePlots(const std::vector<FrameRecord>& truth, const std::vector<FrameRecord>& estimate,
                const EvalReport& report, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error(dir + ": cannot create plot folder: " + ec.message());
  const auto pairs = pairFrames(truth, estimate);
  const auto shade = changeIntervals(report);
  for (int i = 0; i < kStateDim; ++i) {
    if (i >= kPaperStateDim && std::isnan(report.dofMse[idx(i)])) break;  // no thumb DOF in one
    const std::string name(stateName(i));
    cv::Mat img(360, 1000, CV_8UC3, kWhite);
    drawSeries(img, {0, 0, img.cols, img.rows}, dofSeries(pairs, i),
               {name + ": estimate vs ground truth", "frame", i < kRx ? "mm" : "rad", shade});
    writePng((std::filesystem::path(dir) / ("dof_" + name + ".png")).string(), img);
  }
  writePng((std::filesystem::path(dir) / "errors.png").string(), errorPlot(report));
}

}  // namespace handtrack
