#include "handtrack/filter/tracker_config.hpp"

#include <cmath>
#include <functional>
#include <map>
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
  double nonNegative(const cv::FileNode& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v >= 0 && std::isfinite(v))) throwFileError(source, key, "must be a finite number, 0 or more");
    return v;
  }
  double fraction(const cv::FileNode& n, const std::string& key) const {
    const double v = number(n, key);
    if (!(v >= 0 && v <= 1)) throwFileError(source, key, "must lie in [0, 1]");
    return v;
  }
};

std::map<std::string, Setter> setters(TrackerConfig& c, const Parser& p) {
  std::map<std::string, Setter> s;
  FilterParams& f = c.filter;
  s["filter.particles"] = [&](auto& n, auto& k) { f.particles = p.integer(n, k, 1); };
  s["filter.seed"] = [&](auto& n, auto& k) { f.seed = static_cast<uint64_t>(p.integer(n, k, 0)); };
  s["hand.thumb"] = [&](auto& n, auto& k) {
    const std::string v = n.isString() ? static_cast<std::string>(n) : std::string();
    if (v == "tracked") c.hand.thumb = HandParams::Thumb::kTracked;
    else if (v == "fixed") c.hand.thumb = HandParams::Thumb::kFixed;
    else throwFileError(p.source, k, "must be 'tracked' or 'fixed'");
  };
  // 14 values (the paper's DOF; the thumb's keep theirs) or 17.
  s["filter.sigma"] = [&](auto& n, auto& k) {
    if (!n.isSeq() || (n.size() != kStateDim && n.size() != kPaperStateDim))
      throwFileError(p.source, k, "expected 14 or 17 numbers (the state's DOF in order)");
    for (int i = 0; i < static_cast<int>(n.size()); ++i) {
      f.sigma[i] = p.number(n[i], k);
      if (f.sigma[i] < 0) throwFileError(p.source, k, "must not be negative");
    }
  };
  s["filter.resampling"] = [&](auto& n, auto& k) {
    const std::string v = static_cast<std::string>(n);
    if (v == "partitioned") f.resampling = ResamplingMode::kPartitioned;
    else if (v == "factored") f.resampling = ResamplingMode::kFactored;
    else throwFileError(p.source, k, "must be 'partitioned' or 'factored'");
  };
  s["filter.pose_fraction"] = [&](auto& n, auto& k) { f.poseFraction = p.fraction(n, k); };
  s["filter.thumb_share"] = [&](auto& n, auto& k) { f.thumbShare = p.fraction(n, k); };
  s["filter.per_finger_draws"] = [&](auto& n, auto& k) { f.perFingerDraws = p.fraction(n, k); };
  s["filter.per_finger_after_fitted"] = [&](auto& n, auto& k) { f.perFingerAfterFitted = p.integer(n, k, 0); };
  s["filter.thumb_move_share"] = [&](auto& n, auto& k) { f.thumbMoveShare = p.fraction(n, k); };
  s["filter.thumb_rest_jump"] = [&](auto& n, auto& k) { f.thumbRestJump = p.fraction(n, k); };
  s["filter.thumb_jump_fraction"] = [&](auto& n, auto& k) { f.thumbJumpFraction = p.fraction(n, k); };
  s["filter.thumb_return"] = [&](auto& n, auto& k) { f.thumbReturn = p.fraction(n, k); };
  s["filter.thumb_pace_frames"] = [&](auto& n, auto& k) { f.thumbPaceFrames = p.integer(n, k, 0); };
  s["filter.thumb_pace_full"] = [&](auto& n, auto& k) { f.thumbPaceFull = p.positive(n, k); };
  s["filter.thumb_pace_floor"] = [&](auto& n, auto& k) { f.thumbPaceFloor = p.fraction(n, k); };
  s["filter.finger_jump_fraction"] = [&](auto& n, auto& k) { f.fingerJumpFraction = p.fraction(n, k); };
  s["filter.hand_jump_fraction"] = [&](auto& n, auto& k) { f.handJumpFraction = p.fraction(n, k); };
  s["filter.velocity_fraction"] = [&](auto& n, auto& k) { f.velocityFraction = p.fraction(n, k); };
  s["filter.extra_iteration_drop"] = [&](auto& n, auto& k) { f.extraIterationDrop = p.fraction(n, k); };
  s["filter.iterations_per_frame"] = [&](auto& n, auto& k) { f.iterationsPerFrame = p.integer(n, k, 1); };
  s["filter.second_view_share"] = [&](auto& n, auto& k) { f.secondViewShare = p.fraction(n, k); };
  s["filter.refine_rounds"] = [&](auto& n, auto& k) { f.refineRounds = p.integer(n, k, 0); };
  s["filter.refine_step"] = [&](auto& n, auto& k) { f.refineStep = p.positive(n, k); };
  s["filter.interleave_views"] = [&](auto& n, auto& k) { f.interleaveViews = p.integer(n, k, 0) != 0; };
  InitParams& i = c.init;
  s["init.min_blob_pixels"] = [&](auto& n, auto& k) { i.minBlobPixels = p.integer(n, k, 1); };
  s["init.iterations"] = [&](auto& n, auto& k) { i.iterations = p.integer(n, k, 0); };
  s["init.thumb_from"] = [&](auto& n, auto& k) { i.thumbFrom = p.fraction(n, k); };
  s["init.second_view_share"] = [&](auto& n, auto& k) { i.secondViewShare = p.fraction(n, k); };
  s["init.sigma_scale"] = [&](auto& n, auto& k) { i.sigmaScale = p.positive(n, k); };
  s["init.lambda_scale"] = [&](auto& n, auto& k) { i.lambdaScale = p.positive(n, k); };
  s["init.palm_centre_depth_mm"] = [&](auto& n, auto& k) { i.palmCentreDepthMm = p.number(n, k); };
  s["init.palm_check_frames"] = [&](auto& n, auto& k) { i.palmCheckFrames = p.integer(n, k, 0); };
  s["init.loss_quality"] = [&](auto& n, auto& k) { i.lossQuality = p.fraction(n, k); };
  s["init.min_edge"] = [&](auto& n, auto& k) { i.minEdge = p.fraction(n, k); };
  s["init.max_depth_gap_mm"] = [&](auto& n, auto& k) { i.maxDepthGapMm = p.number(n, k); };
  SizeCheckParams& sc = i.sizeCheck;
  s["init.size_check_frames"] = [&](auto& n, auto& k) { sc.frames = p.integer(n, k, 0); };
  s["init.min_on_skin"] = [&](auto& n, auto& k) { sc.minOnSkin = p.fraction(n, k); };
  s["init.far_gap_mm"] = [&](auto& n, auto& k) { sc.farGapMm = p.nonNegative(n, k); };
  s["init.max_skin_beyond"] = [&](auto& n, auto& k) { sc.maxSkinBeyond = p.fraction(n, k); };
  s["init.near_gap_mm"] = [&](auto& n, auto& k) { sc.nearGapMm = p.nonNegative(n, k); };
  s["init.held_min_on_skin"] = [&](auto& n, auto& k) { sc.heldMinOnSkin = p.fraction(n, k); };
  s["init.held_max_skin_beyond"] = [&](auto& n, auto& k) { sc.heldMaxSkinBeyond = p.fraction(n, k); };
  s["init.held_min_pixels"] = [&](auto& n, auto& k) { sc.heldMinPixels = p.nonNegative(n, k); };
  s["init.loss_frames"] = [&](auto& n, auto& k) { i.lossFrames = p.integer(n, k, 1); };
  RatingParams& r = c.rating;
  s["rating.lambda"] = [&](auto& n, auto& k) { r.lambda = static_cast<float>(p.positive(n, k)); };
  s["rating.weight_edge"] = [&](auto& n, auto& k) { r.weightEdge = static_cast<float>(p.fraction(n, k)); };
  s["rating.weight_area"] = [&](auto& n, auto& k) { r.weightArea = static_cast<float>(p.fraction(n, k)); };
  s["rating.weight_collision"] = [&](auto& n, auto& k) { r.weightCollision = static_cast<float>(p.fraction(n, k)); };
  s["rating.weight_depth"] = [&](auto& n, auto& k) { r.weightDepth = static_cast<float>(p.fraction(n, k)); };
  s["rating.depth_cap_mm"] = [&](auto& n, auto& k) { r.zbuffer.depthCapMm = static_cast<float>(p.positive(n, k)); };
  s["rating.edge_depth_gap_mm"] = [&](auto& n, auto& k) { r.zbuffer.edgeDepthGapMm = static_cast<float>(p.positive(n, k)); };
  s["rating.row_step"] = [&](auto& n, auto& k) {
    r.zbuffer.rowStep = p.integer(n, k, 1);
    if (r.zbuffer.rowStep != 1 && r.zbuffer.rowStep != 2 && r.zbuffer.rowStep != 4)
      throwFileError(p.source, k, "must be 1, 2 or 4");
  };
  s["rating.collision_tolerance_mm"] = [&](auto& n, auto& k) { r.collision.toleranceMm = static_cast<float>(p.number(n, k)); };
  s["rating.collision_scale_mm"] = [&](auto& n, auto& k) { r.collision.scaleMm = static_cast<float>(p.positive(n, k)); };
  CueParams& q = c.cues;
  s["cues.processing_width"] = [&](auto& n, auto& k) { q.processing.width = p.integer(n, k, 16); };
  s["cues.processing_height"] = [&](auto& n, auto& k) { q.processing.height = p.integer(n, k, 16); };
  auto hsv = [&](int& field, int hi) {
    return [&field, &p, hi](const cv::FileNode& n, const std::string& k) {
      field = p.integer(n, k, 0);
      if (field > hi) throwFileError(p.source, k, "must be at most " + std::to_string(hi));
    };
  };
  s["cues.hue_lo"] = hsv(q.skin.hueLo, 179);
  s["cues.hue_hi"] = hsv(q.skin.hueHi, 179);
  s["cues.sat_lo"] = hsv(q.skin.satLo, 255);
  s["cues.sat_hi"] = hsv(q.skin.satHi, 255);
  s["cues.val_lo"] = hsv(q.skin.valLo, 255);
  s["cues.val_hi"] = hsv(q.skin.valHi, 255);
  s["cues.skin_learn_rate"] = [&](auto& n, auto& k) { q.skinLearnRate = p.fraction(n, k); };
  s["cues.hand_pixel_budget"] = [&](auto& n, auto& k) { q.budget.handPixels = p.integer(n, k, 0); };
  s["cues.budget_min_scale"] = [&](auto& n, auto& k) {
    q.budget.minScale = p.fraction(n, k);
    if (q.budget.minScale * kBudgetSteps < 1) throwFileError(p.source, k, "must be at least 1/16");
  };
  s["cues.budget_max_scale"] = [&](auto& n, auto& k) {
    q.budget.maxScale = p.number(n, k);
    if (q.budget.maxScale * kBudgetSteps < 1) throwFileError(p.source, k, "must be at least 1/16");
  };
  s["cues.search_scale"] = [&](auto& n, auto& k) {
    q.budget.searchScale = p.fraction(n, k);
    if (q.budget.searchScale * kBudgetSteps < 1) throwFileError(p.source, k, "must be at least 1/16");
  };
  s["cues.morphology_radius"] = [&](auto& n, auto& k) { q.morphologyRadius = p.integer(n, k, 0); };
  s["cues.edge_mask_dilation"] = [&](auto& n, auto& k) { q.edgeMaskDilation = p.integer(n, k, 0); };
  StereoMatchParams& m = q.stereo;
  s["cues.stereo_block_size"] = [&](auto& n, auto& k) {
    m.blockSize = p.integer(n, k, 1);
    if (m.blockSize % 2 == 0) throwFileError(p.source, k, "must be odd");
  };
  s["cues.stereo_uniqueness"] = [&](auto& n, auto& k) { m.uniqueness = p.integer(n, k, 0); };
  s["cues.stereo_stride"] = [&](auto& n, auto& k) { m.stride = p.integer(n, k, 1); };
  s["cues.stereo_margin_mm"] = [&](auto& n, auto& k) { m.marginMm = p.nonNegative(n, k); };
  WristCutParams& w = c.wristCut;
  s["cues.wrist_cut_mm"] = [&](auto& n, auto& k) {
    w.marginMm = p.number(n, k);
    if (!(w.marginMm >= 0)) throwFileError(p.source, k, "must be 0 (no cut) or a distance in mm");
  };
  s["cues.wrist_cut_min_foreshortening"] = [&](auto& n, auto& k) { w.minForeshortening = p.fraction(n, k); };
  s["cues.wrist_cut_min_forearm_mm"] = [&](auto& n, auto& k) {
    w.minForearmMm = p.number(n, k);
    if (!(w.minForearmMm >= 0)) throwFileError(p.source, k, "must be 0 (always cut) or a length in mm");
  };
  SizeParams& z = c.size;
  s["size.fit"] = [&](auto& n, auto& k) { z.fit = p.integer(n, k, 0) != 0; };
  s["size.sigma"] = [&](auto& n, auto& k) { z.sigma = p.fraction(n, k); };
  s["size.initial_spread"] = [&](auto& n, auto& k) { z.initialSpread = p.fraction(n, k); };
  s["size.lo"] = [&](auto& n, auto& k) { z.lo = p.positive(n, k); };
  s["size.hi"] = [&](auto& n, auto& k) { z.hi = p.positive(n, k); };
  s["size.settle_frames"] = [&](auto& n, auto& k) { z.settleFrames = p.integer(n, k, 0); };
  s["size.auto_fit_frames"] = [&](auto& n, auto& k) { z.autoFitFrames = p.integer(n, k, 0); };
  s["size.auto_fit_larger"] = [&](auto& n, auto& k) { z.autoFitLarger = p.integer(n, k, 0) != 0; };
  s["size.fitting_extra_iteration_drop"] = [&](auto& n, auto& k) { z.fittingExtraIterationDrop = p.fraction(n, k); };
  ShapeFitParams& sh = c.shape;
  s["shape.fit"] = [&](auto& n, auto& k) { sh.fit = p.integer(n, k, 0) != 0; };
  s["shape.frames"] = [&](auto& n, auto& k) { sh.frames = p.integer(n, k, 0); };
  s["shape.step"] = [&](auto& n, auto& k) { sh.step = p.fraction(n, k); };
  s["shape.lo"] = [&](auto& n, auto& k) { sh.lo = p.positive(n, k); };
  s["shape.hi"] = [&](auto& n, auto& k) { sh.hi = p.positive(n, k); };
  s["shape.rounds"] = [&](auto& n, auto& k) { sh.rounds = p.integer(n, k, 1); };
  s["shape.margin"] = [&](auto& n, auto& k) {
    sh.margin = p.number(n, k);
    if (!(sh.margin >= 0)) throwFileError(p.source, k, "must be 0 or more (standard errors of the probes' mean gain)");
  };
  OutputParams& out = c.output;
  s["output.smoothing"] = [&](auto& n, auto& k) { out.smoothing = p.integer(n, k, 0) != 0; };
  s["output.min_cutoff_hz"] = [&](auto& n, auto& k) { out.minCutoffHz = p.positive(n, k); };
  s["output.beta"] = [&](auto& n, auto& k) { out.beta = p.number(n, k); };
  s["output.d_cutoff_hz"] = [&](auto& n, auto& k) { out.dCutoffHz = p.positive(n, k); };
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
      const auto it = table.find(key);
      if (it == table.end()) throwFileError(source, key, "unknown key");
      it->second(value, key);
    }
  }
  const SkinThresholds& sk = base.cues.skin;
  if (sk.satLo > sk.satHi) throwFileError(source, "cues.sat_lo", "above sat_hi");
  if (sk.valLo > sk.valHi) throwFileError(source, "cues.val_lo", "above val_hi");
  if (base.filter.fingerJumpFraction + base.filter.handJumpFraction > 1.0)
    throwFileError(source, "filter.finger_jump_fraction + hand_jump_fraction", "together above 1");
  if (!(base.size.lo <= 1.0 && 1.0 <= base.size.hi))
    throwFileError(source, "size.lo, size.hi", "must hold 1 between them (lo <= 1 <= hi)");
  if (!(base.shape.lo <= 1.0 && 1.0 <= base.shape.hi))
    throwFileError(source, "shape.lo, shape.hi", "must hold 1 between them (lo <= 1 <= hi)");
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

TrackerConfig defaultTrackerConfig() {
  return parseTrackerConfig(std::string(embedded::tracker_default_yml),
                            "<embedded tracker_default.yml>", TrackerConfig{});
}

TrackerConfig loadTrackerConfig(const std::string& path) {
  return parseTrackerConfig(readTextFile(path, "config file"), path, defaultTrackerConfig());
}

}  // namespace handtrack
