#include "handtrack/filter/tracker_config.hpp"

#include <cmath>
#include <functional>
#include <algorithm>
#include <utility>
#include <vector>
#include <opencv2/core.hpp>

#include "handtrack/common/errors.hpp"
#include "handtrack/common/text_files.hpp"
#include "handtrack_embedded.hpp"

namespace handtrack {
namespace {

// One setter per accepted key, so parsing, validation and the unknown-key check share one
// table.
using Setter = std::function<void(const cv::FileNode&, const std::string& key)>;

struct Parser {
  std::string source;

  double number(const cv::FileNode& n, const std::string& key) const {
    if (!n.isReal() && !n.isInt()) throwFileError(source, key, "not a number");
    return static_cast<double>(n);
  }
  int integer(const cv::FileNode& n, const std::string& key, int lo) const {
    if (!n.isInt()) throwFileError(source, key, "not an integer");
    const int v = static_cast<int>(n);
    if (v < lo) throwFileError(source, key, "must be at least " + std::to_string(lo));
    return v;
  }
  double positive(const cv::FileNode& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v > 0)) throwFileError(source, key, "must be positive");
    return v;
  }
  double fraction(const cv::FileNode& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v >= 0 && v <= 1)) throwFileError(source, key, "must lie in [0, 1]");
    return v;
  }
};

// The accepted keys in the order of the default file, each with its setter: parsing,
// validation, the unknown-key check and trackerConfigKeys() share this one table.
std::vector<std::pair<std::string, Setter>> setters(TrackerConfig& c, const Parser& p) {
  std::vector<std::pair<std::string, Setter>> s;
  auto add = [&s](const char* key, Setter set) { s.emplace_back(key, std::move(set)); };
  add("hand.thumb", [&](auto& n, auto& k) {
    const std::string v = n.isString() ? static_cast<std::string>(n) : std::string();
    if (v == "tracked") c.hand.thumb = HandParams::Thumb::kTracked;
    else if (v == "fixed") c.hand.thumb = HandParams::Thumb::kFixed;
    else if (v == "hand_file") c.hand.thumb = HandParams::Thumb::kAsHandFile;
    else throwFileError(p.source, k, "must be 'hand_file', 'tracked' or 'fixed'");
  });
  FilterParams& f = c.filter;
  add("filter.particles", [&](auto& n, auto& k) { f.particles = p.integer(n, k, 1); });
  add("filter.seed", [&](auto& n, auto& k) { f.seed = static_cast<uint64_t>(p.integer(n, k, 0)); });
  // 14 values (the paper's DOF; the thumb's keep theirs) or 17.
  add("filter.sigma", [&](auto& n, auto& k) {
    if (!n.isSeq() || (n.size() != kStateDim && n.size() != kPaperStateDim))
      throwFileError(p.source, k, "expected 14 or 17 numbers (the state's DOF in order)");
    for (int i = 0; i < static_cast<int>(n.size()); ++i) {
      f.sigma[i] = p.number(n[i], k);
      if (f.sigma[i] < 0) throwFileError(p.source, k, "must not be negative");
    }
  });
  add("filter.iterations_per_frame", [&](auto& n, auto& k) { f.iterationsPerFrame = p.integer(n, k, 1); });
  add("filter.second_view_share", [&](auto& n, auto& k) { f.secondViewShare = p.fraction(n, k); });
  InitParams& i = c.init;
  add("init.iterations", [&](auto& n, auto& k) { i.iterations = p.integer(n, k, 0); });
  add("init.palm_check_frames", [&](auto& n, auto& k) { i.palmCheckFrames = p.integer(n, k, 0); });
  add("init.loss_quality", [&](auto& n, auto& k) { i.lossQuality = p.fraction(n, k); });
  add("init.min_edge", [&](auto& n, auto& k) { i.minEdge = p.fraction(n, k); });
  add("init.loss_frames", [&](auto& n, auto& k) { i.lossFrames = p.integer(n, k, 1); });
  add("init.max_depth_gap_mm", [&](auto& n, auto& k) { i.maxDepthGapMm = p.number(n, k); });
  add("init.size_check_frames", [&](auto& n, auto& k) { i.sizeCheck.frames = p.integer(n, k, 0); });
  RatingParams& r = c.rating;
  add("rating.lambda", [&](auto& n, auto& k) { r.lambda = static_cast<float>(p.positive(n, k)); });
  add("rating.weight_edge", [&](auto& n, auto& k) { r.weightEdge = static_cast<float>(p.fraction(n, k)); });
  add("rating.weight_area", [&](auto& n, auto& k) { r.weightArea = static_cast<float>(p.fraction(n, k)); });
  add("rating.weight_collision", [&](auto& n, auto& k) { r.weightCollision = static_cast<float>(p.fraction(n, k)); });
  add("rating.weight_depth", [&](auto& n, auto& k) { r.weightDepth = static_cast<float>(p.fraction(n, k)); });
  add("rating.row_step", [&](auto& n, auto& k) {
    r.zbuffer.rowStep = p.integer(n, k, 1);
    if (r.zbuffer.rowStep != 1 && r.zbuffer.rowStep != 2 && r.zbuffer.rowStep != 4)
      throwFileError(p.source, k, "must be 1, 2 or 4");
  });
  CueParams& q = c.cues;
  add("cues.processing_width", [&](auto& n, auto& k) { q.processing.width = p.integer(n, k, 16); });
  add("cues.processing_height", [&](auto& n, auto& k) { q.processing.height = p.integer(n, k, 16); });
  add("cues.hand_pixel_budget", [&](auto& n, auto& k) { q.budget.handPixels = p.integer(n, k, 0); });
  auto hsv = [&](int& field, int hi) {
    return [&field, &p, hi](const cv::FileNode& n, const std::string& k) {
      field = p.integer(n, k, 0);
      if (field > hi) throwFileError(p.source, k, "must be at most " + std::to_string(hi));
    };
  };
  add("cues.hue_lo", hsv(q.skin.hueLo, 179));
  add("cues.hue_hi", hsv(q.skin.hueHi, 179));
  add("cues.sat_lo", hsv(q.skin.satLo, 255));
  add("cues.sat_hi", hsv(q.skin.satHi, 255));
  add("cues.val_lo", hsv(q.skin.valLo, 255));
  add("cues.val_hi", hsv(q.skin.valHi, 255));
  add("cues.skin_learn_rate", [&](auto& n, auto& k) { q.skinLearnRate = p.fraction(n, k); });
  add("cues.wrist_cut_mm", [&](auto& n, auto& k) {
    c.wristCut.marginMm = p.number(n, k);
    if (!(c.wristCut.marginMm >= 0)) throwFileError(p.source, k, "must be 0 (no cut) or a distance in mm");
  });
  SizeParams& z = c.size;
  add("size.fit", [&](auto& n, auto& k) { z.fit = p.integer(n, k, 0) != 0; });
  add("size.lo", [&](auto& n, auto& k) { z.lo = p.positive(n, k); });
  add("size.hi", [&](auto& n, auto& k) { z.hi = p.positive(n, k); });
  add("size.settle_frames", [&](auto& n, auto& k) { z.settleFrames = p.integer(n, k, 0); });
  add("size.auto_fit_frames", [&](auto& n, auto& k) { z.autoFitFrames = p.integer(n, k, 0); });
  add("shape.fit", [&](auto& n, auto& k) { c.shape.fit = p.integer(n, k, 0) != 0; });
  add("shape.frames", [&](auto& n, auto& k) { c.shape.frames = p.integer(n, k, 0); });
  OutputParams& out = c.output;
  add("output.smoothing", [&](auto& n, auto& k) { out.smoothing = p.integer(n, k, 0) != 0; });
  add("output.min_cutoff_hz", [&](auto& n, auto& k) { out.minCutoffHz = p.positive(n, k); });
  add("output.beta", [&](auto& n, auto& k) { out.beta = p.number(n, k); });
  add("output.d_cutoff_hz", [&](auto& n, auto& k) { out.dCutoffHz = p.positive(n, k); });
  return s;
}

TrackerConfig parseConfig(const std::string& yaml, const std::string& source, TrackerConfig base) {
  const cv::FileStorage fs = openYamlText(yaml, source, "config");
  const Parser p{source};
  const auto table = setters(base, p);
  for (const cv::FileNode section : fs.root()) {
    const std::string name = section.name();
    if (!section.isMap()) throwFileError(source, name, "unknown section (expected hand, filter, init, rating, cues, size, shape or output)");
    for (const cv::FileNode value : section) {
      const std::string key = name + "." + value.name();
      const auto it = std::find_if(table.begin(), table.end(), [&](const auto& e) { return e.first == key; });
      if (it == table.end()) throwFileError(source, key, "unknown key");
      it->second(value, key);
    }
  }
  const SkinThresholds& sk = base.cues.skin;
  if (sk.satLo > sk.satHi) throwFileError(source, "cues.sat_lo", "above sat_hi");
  if (sk.valLo > sk.valHi) throwFileError(source, "cues.val_lo", "above val_hi");
  if (!(base.size.lo <= 1.0 && 1.0 <= base.size.hi))
    throwFileError(source, "size.lo, size.hi", "must hold 1 between them (lo <= 1 <= hi)");
  const RatingParams& r = base.rating;
  if (!(r.weightEdge + r.weightArea + r.weightCollision > 0))
    throwFileError(source, "rating.weight_*", "the weights must not all be zero");
  return base;
}

}  // namespace

TrackerConfig parseTrackerConfig(const std::string& yaml, const std::string& source,
                                 TrackerConfig base) {
  return namingSource(source, [&] { return parseConfig(yaml, source, base); });
}

HandModel withHandParams(const HandModel& model, const HandParams& p) {
  if (p.thumb == HandParams::Thumb::kAsHandFile) return model;
  return model.withThumbTracked(p.thumb == HandParams::Thumb::kTracked);
}

std::vector<std::string> trackerConfigKeys() {
  TrackerConfig c;
  const Parser p{"<keys>"};
  std::vector<std::string> keys;
  for (const auto& [key, set] : setters(c, p)) keys.push_back(key);
  return keys;
}

TrackerConfig defaultTrackerConfig() {
  return parseTrackerConfig(std::string(embedded::tracker_default_yml),
                            "<embedded tracker_default.yml>", TrackerConfig{});
}

TrackerConfig loadTrackerConfig(const std::string& path) {
  return parseTrackerConfig(readTextFile(path, "config file"), path, defaultTrackerConfig());
}

}  // namespace handtrack
