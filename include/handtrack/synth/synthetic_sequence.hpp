// `handtrack synth`: a rendered stereo sequence with ground truth, in the layout of DESIGN.md
// (DIR/left, DIR/right, DIR/calib.yml, DIR/truth.jsonl).
#pragma once
#include <cstdint>
#include <optional>
#include <string>

#include "handtrack/model/hand_model.hpp"
#include "handtrack/synth/renderer.hpp"
#include "handtrack/camera/stereo_camera.hpp"

namespace handtrack {

// A bare forearm joined to the wrist (`synth --forearm`, the common short-sleeved case): a
// round cone from the wrist away from the fingers, in the hand's skin, its wrist flexing and
// deviating slowly. It is not the hand: the truth is the hand's alone, and the tracker must
// not be pulled along it.
struct Forearm {
  double lengthMm = 250;      // wrist to where it is cut (out of view at hand distances)
  double wristRadiusMm = 23;  // scaled with the hand
  double elbowRadiusMm = 32;
  double flexRad = 0.35;      // wrist flexion amplitude (toward the palm), period 90 frames
  double deviationRad = 0.15; // radial/ulnar deviation amplitude, period 130 frames
};

// The forearm's cone in frame `frame` for a hand with these keypoints (camera frame, mm) and
// scale (HandGeometry::scale times any size factor).
Segment forearmSegment(const Keypoints& kp, const Forearm& f, double scale, int frame);

struct SynthOptions {
  std::string outDir;
  int frames = 300;
  uint64_t seed = 1;
  std::string motion = "transitions";
  RenderOptions render;  // its seed is set from `seed`
  bool writeDepth = false;  // also DIR/depth/{left,right}/NNNNNN.png, uint16 mm (0 = none)
  // Frames absentFirst..absentLast (inclusive) are rendered without the hand, as if it had
  // left the view; their truth lines say "valid": false. None when absentFirst < 0.
  int absentFirst = -1, absentLast = -1;
  std::optional<Forearm> forearm;  // none by default
  // The whole motion turned this far (degrees) about the left camera's axis (`synth --roll`):
  // the hand and its forearm come in from another border (180: from the top, as a hand
  // reaching down from above the cameras does).
  double rollDeg = 0;
};

// Parses `synth --absent A-B` (frame numbers, 0 <= A <= B) into o.absentFirst/absentLast;
// throws handtrack::Error naming the option otherwise.
void parseAbsentRange(const std::string& text, SynthOptions& o);

// The default stereo camera: 640x480, f = 525 px, principal point at the centre,
// baseline 90 mm along x, no lens distortion.
StereoCamera defaultSyntheticCamera();

// Two of the default camera's cameras `degrees` apart on a circle about a point 450 mm in
// front of the left one, both looking at it (`synth --converge`: two webcams on a desk,
// turned toward the hand); 0 gives defaultSyntheticCamera(). Throws handtrack::Error
// outside [0, 120).
StereoCamera convergingSyntheticCamera(double degrees);

// Renders and writes the sequence; returns the number of frames written. Throws
// handtrack::Error on bad options or when a file cannot be written.
int writeSyntheticSequence(const SynthOptions& o, const HandModel& model,
                           const StereoCamera& camera);

}  // namespace handtrack
