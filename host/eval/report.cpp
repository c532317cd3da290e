// The evaluation report as text (`handtrack eval`) and as JSON (`--json`).
#include "eval_detail.hpp"

namespace handtrack {
namespace eval_detail {
namespace {

std::string statsLine(const std::string& name, const ErrorStats& s) {
  return format("  %-16s %7d %10s %10s %10s %10s\n", name.c_str(), s.count,
                num(s.mean, 3).c_str(), num(s.median, 3).c_str(), num(s.rms, 3).c_str(),
                num(s.max, 3).c_str());
}

std::string pckText(const std::string& name, const PckCurve& c) {
  std::string out = "PCK, " + name + " (fraction of keypoints with error <= threshold):\n";
  for (size_t i = 0; i < c.thresholdsMm.size(); ++i) {
    out += format("  %5.1f mm: %s", c.thresholdsMm[i], num(c.fraction[i], 3).c_str());
    if (i % 6 == 5 || i + 1 == c.thresholdsMm.size()) out += "\n";
  }
  out += format("  AUC %.0f-%.0f mm: %s\n", c.thresholdsMm.front(), c.thresholdsMm.back(),
                num(c.auc, 4).c_str());
  return out;
}

std::string stateText(const EvalReport& r) {
  std::string out = "state error per DOF             MSE         RMSE\n";
  for (int i = 0; i < kStateDim; ++i) {
    if (i >= kPaperStateDim && std::isnan(r.dofMse[idx(i)])) {
      out += "  (thumb DOF: not in both files, the thumb fixed in one of them)\n";
      break;
    }
    const char* unit = i < kRx ? "mm" : "rad";
    out += format("  %-12s %-4s %12s %12s\n", std::string(stateName(i)).c_str(), unit,
                  num(r.dofMse[idx(i)], 6).c_str(), num(r.dofRmse[idx(i)], 6).c_str());
  }
  return out;
}

std::string convergenceText(const EvalReport& r) {
  int converged = 0;
  for (const auto& e : r.convergence) converged += e.converged ? 1 : 0;
  std::string out = format(
      "frames to converge after each change (theta_MCP MSE <= %g rad^2 for %d frame(s)): "
      "%d changes, %d converged\n",
      r.options.convergeThresholdRad2, r.options.convergeHoldFrames,
      static_cast<int>(r.convergence.size()), converged);
  return out + formatConvergenceTable(r.table);
}

// Statistics without data are NaN; JSON has no NaN, so they become null in the object itself
// (not only when dumped), for callers that read the object.
void nullNonFinite(nlohmann::json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    j = nullptr;
  else if (j.is_structured())
    for (auto& v : j) nullNonFinite(v);
}

nlohmann::json statsJson(const ErrorStats& s) {
  return {{"count", s.count}, {"mean", s.mean}, {"median", s.median}, {"rms", s.rms},
          {"max", s.max}};
}

nlohmann::json pckJson(const PckCurve& c) {
  return {{"thresholds_mm", c.thresholdsMm}, {"fraction", c.fraction}, {"auc", c.auc}};
}

nlohmann::json tableJson(const ConvergenceTable& t) {
  nlohmann::json rows = nlohmann::json::array(), conv = nlohmann::json::array();
  for (int to = 1; to <= t.numPostures; ++to) {
    nlohmann::json row = nlohmann::json::array(), convRow = nlohmann::json::array();
    for (int from = 1; from <= t.numPostures; ++from) {
      const ConvergenceCell& c = t.at(to, from);
      row.push_back(c.events > 0 ? nlohmann::json(c.meanFrames) : nlohmann::json());
      convRow.push_back(c.events > 0 ? nlohmann::json(c.allConverged) : nlohmann::json());
    }
    rows.push_back(row);
    conv.push_back(convRow);
  }
  return {{"num_postures", t.numPostures}, {"rows_to_columns_from", rows},
          {"all_converged", conv}, {"pairs", t.pairs}, {"average_frames", t.averageFrames}};
}

nlohmann::json eventJson(const ConvergenceEvent& e) {
  return {{"from", e.fromPosture},           {"to", e.toPosture},
          {"first_change_frame", e.firstChangeFrame},
          {"last_change_frame", e.lastChangeFrame},
          {"hold_length", e.holdLength},     {"frames", e.frames},
          {"converged", e.converged}};
}

nlohmann::json frameJson(const FrameError& f) {
  return {{"frame", f.frame},
          {"phase", f.phase},
          {"present", f.present},
          {"hand_in_view", f.handInView},
          {"said_valid", f.saidValid},
          {"evaluated", f.evaluated},
          {"mcp_mse_rad2", f.mcpMseRad2},
          {"wrist_mm", f.wristMm},
          {"orientation_rad", f.orientationRad},
          {"keypoint_mean_mm", f.keypointMeanMm},
          {"written_keypoint_mean_mm", f.writtenKeypointMeanMm}};
}

}  // namespace

}  // namespace eval_detail

using namespace eval_detail;

std::string formatReport(const EvalReport& r) {
  std::string out = "handtrack evaluation\n";
  out += format("frames: truth %d, estimate %d, missing %d, invalid (hand lost) %d, "
                "evaluated %d\n\n",
                r.truthFrames, r.estimateFrames, r.missingFrames, r.invalidFrames,
                r.evaluatedFrames);
  out += stateText(r);
  out += format("orientation as a whole (angle of R_est^T R_true): MSE %s rad^2, RMSE %s rad, "
                "mean %s, median %s, max %s rad\n",
                num(r.orientationMseRad2, 6).c_str(), num(r.orientationRmseRad).c_str(),
                num(r.orientationRad.mean).c_str(), num(r.orientationRad.median).c_str(),
                num(r.orientationRad.max).c_str());
  out += format("wrist position error: mean %s, median %s, RMSE %s, max %s mm\n",
                num(r.wristMm.mean, 2).c_str(), num(r.wristMm.median, 2).c_str(),
                num(r.wristMm.rms, 2).c_str(), num(r.wristMm.max, 2).c_str());
  out += format("mean squared theta_MCP error per frame: mean %s, max %s rad^2\n",
                num(r.mcpMseRad2.mean, 5).c_str(), num(r.mcpMseRad2.max, 5).c_str());
  out += format("  outside changes (%d frames): mean %s, max %s rad^2 at frame %d\n\n",
                r.holdFrames, num(r.holdMcpMseMean, 5).c_str(), num(r.holdMcpMseMax, 5).c_str(),
                r.holdMcpMseMaxFrame);
  out += "keypoint end-point error (mm):\n";
  out += format("  %-16s %7s %10s %10s %10s %10s\n", "", "count", "mean", "median", "RMSE", "max");
  const KeypointErrors& k = r.keypoints;
  out += statsLine("all (0-20)", k.all);
  out += statsLine("fingers (5-20)", k.fingers);
  out += statsLine("fingertips", k.fingertips);
  for (size_t f = 0; f < k.perFinger.size(); ++f) out += statsLine(kFingerNames[f], k.perFinger[f]);
  // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on "\n" + std::string.
  out += '\n';
  out += pckText("all 21 keypoints", k.pckAll);
  out += pckText("keypoints 5-20", k.pckFingers);
  const ValidityStats& v = r.validity;
  out += format("\nvalid as a detector (mean keypoint error of the pose written, valid or not):\n"
                "  over %s mm: %d frames, %d of them valid (%s %% of them, %s %% of all %d frames)\n"
                "  under %s mm: %d frames, %d of them invalid (%s %%)\n",
                num(v.wrongMm, 0).c_str(), v.wrong, v.wrongValid,
                num(v.wrong ? 100.0 * v.wrongValid / v.wrong : 0.0, 1).c_str(),
                num(v.frames ? 100.0 * v.wrongValid / v.frames : 0.0, 1).c_str(), v.frames,
                num(v.rightMm, 0).c_str(), v.right, v.rightInvalid,
                num(v.right ? 100.0 * v.rightInvalid / v.right : 0.0, 1).c_str());
  if (v.absent > 0) {
    out += format("  hand out of view: %d frames, %d of them valid\n", v.absent, v.absentValid);
    std::string found;
    for (int n : v.refindFrames) found += (found.empty() ? "" : ", ") + (n < 0 ? std::string("never") : std::to_string(n));
    out += "  frames to find it again after each return (under " + num(v.rightMm, 0) + " mm): " +
           (found.empty() ? std::string("(it did not return)") : found) + "\n";
  }
  if (!r.convergence.empty()) {
    out += '\n';
    out += convergenceText(r);
  }
  return out;
}

nlohmann::json reportToJson(const EvalReport& r) {
  nlohmann::json state = nlohmann::json::object();
  for (int i = 0; i < kStateDim; ++i)
    state[std::string(stateName(i))] = {{"mse", r.dofMse[idx(i)]}, {"rmse", r.dofRmse[idx(i)]}};
  nlohmann::json fingers = nlohmann::json::object();
  for (size_t f = 0; f < r.keypoints.perFinger.size(); ++f)
    fingers[kFingerNames[f]] = statsJson(r.keypoints.perFinger[f]);
  nlohmann::json events = nlohmann::json::array(), frames = nlohmann::json::array();
  for (const auto& e : r.convergence) events.push_back(eventJson(e));
  for (const auto& f : r.frames) frames.push_back(frameJson(f));
  nlohmann::json orientation = statsJson(r.orientationRad);
  orientation["mse_rad2"] = r.orientationMseRad2;
  orientation["rmse_rad"] = r.orientationRmseRad;
  nlohmann::json j = {
      {"options",
       {{"converge_threshold_rad2", r.options.convergeThresholdRad2},
        {"converge_hold_frames", r.options.convergeHoldFrames},
        {"pck_thresholds_mm", r.options.pckThresholdsMm}}},
      {"counts",
       {{"truth", r.truthFrames}, {"estimate", r.estimateFrames}, {"missing", r.missingFrames},
        {"invalid", r.invalidFrames}, {"evaluated", r.evaluatedFrames}}},
      {"validity",
       {{"wrong_mm", r.validity.wrongMm}, {"right_mm", r.validity.rightMm},
        {"wrong", r.validity.wrong}, {"wrong_valid", r.validity.wrongValid},
        {"right", r.validity.right}, {"right_invalid", r.validity.rightInvalid},
        {"valid", r.validity.valid}, {"frames", r.validity.frames},
        {"absent", r.validity.absent}, {"absent_valid", r.validity.absentValid},
        {"refind_frames", r.validity.refindFrames}}},
      {"state", state},
      {"orientation_rad", orientation},
      {"wrist_mm", statsJson(r.wristMm)},
      {"mcp_mse_rad2", statsJson(r.mcpMseRad2)},
      {"hold",
       {{"frames", r.holdFrames}, {"mcp_mse_mean", r.holdMcpMseMean},
        {"mcp_mse_max", r.holdMcpMseMax}, {"mcp_mse_max_frame", r.holdMcpMseMaxFrame}}},
      {"keypoints_mm",
       {{"all", statsJson(r.keypoints.all)},
        {"fingers_5_20", statsJson(r.keypoints.fingers)},
        {"fingertips", statsJson(r.keypoints.fingertips)},
        {"per_finger", fingers},
        {"pck_all", pckJson(r.keypoints.pckAll)},
        {"pck_fingers_5_20", pckJson(r.keypoints.pckFingers)}}},
      {"convergence", {{"events", events}, {"table", tableJson(r.table)}}},
      {"per_frame", frames}};
  nullNonFinite(j);
  return j;
}

}  // namespace handtrack
