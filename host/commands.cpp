#include "commands.hpp"

#include <iostream>

#include "handtrack/errors.hpp"
#include "handtrack/hand_model.hpp"
#include "handtrack/synthetic_sequence.hpp"

namespace handtrack::cli {

namespace {

struct HandOptions {
  std::string file;
  std::string side;
  double scale = 0;  // 0: as in the file
};

void addHandOptions(CLI::App* cmd, HandOptions& h) {
  cmd->add_option("--hand", h.file, "hand model YAML (default: the embedded average hand)");
  cmd->add_option("--hand-side", h.side, "right or left (a left hand mirrors the model)")
      ->check(CLI::IsMember({"right", "left"}));
  cmd->add_option("--hand-scale", h.scale, "multiply every size of the hand model");
}

HandModel loadHand(const HandOptions& h) {
  HandModel m = h.file.empty() ? HandModel::defaultModel() : HandModel::load(h.file);
  if (!h.side.empty()) m = m.withSide(h.side == "left" ? HandSide::kLeft : HandSide::kRight);
  if (h.scale != 0) m = m.withScale(h.scale);
  return m;
}

}  // namespace

void addSynthCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("synth", "render a synthetic stereo sequence with ground truth");
  auto o = std::make_shared<SynthOptions>();
  auto hand = std::make_shared<HandOptions>();
  auto background = std::make_shared<std::string>("plain");
  cmd->add_option("--out", o->outDir, "output folder (left/, right/, calib.yml, truth.jsonl)")->required();
  cmd->add_option("--frames", o->frames, "number of stereo frames")->capture_default_str();
  cmd->add_option("--seed", o->seed, "seed of skin tone, background, noise and motion phases")->capture_default_str();
  cmd->add_option("--motion", o->motion, "transitions | sweep")->capture_default_str();
  cmd->add_option("--background", *background, "plain | clutter")->capture_default_str();
  cmd->add_option("--noise", o->render.noiseSigma, "Gaussian sensor noise sigma, grey levels")->capture_default_str();
  cmd->add_flag("--depth", o->writeDepth, "also write depth/{left,right}/NNNNNN.png (uint16 mm)");
  addHandOptions(cmd, *hand);
  cmd->callback([o, hand, background] {
    o->render.background = parseBackground(*background);
    const HandModel model = loadHand(*hand);
    const int n = writeSyntheticSequence(*o, model, defaultSyntheticCamera());
    std::cerr << "handtrack synth: wrote " << n << " stereo frames to " << o->outDir << "\n";
  });
}

void addEvalCommand(CLI::App& app) {
  (void)app;  // added with the evaluator
}

}  // namespace handtrack::cli
