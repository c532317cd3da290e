%YAML:1.0
---
# handtrack tracker defaults. A --config file may set any subset of these keys; a key not
# listed here is an error. docs/config.md says more of each, and perf/RESULTS.md measures them.
hand:
  # hand_file (its thumb.mode), tracked (17 DOF) or fixed at rest (the paper's 14 DOF); track --thumb.
  thumb: hand_file
filter:
  # Particles rated per iteration, 1 or more; the cost grows with them.
  particles: 3000
  # Seed of every random draw of the filter, 0 or more: the same input and seed, the same output.
  seed: 1
  # Diffusion per iteration, state order of DESIGN.md: mm for tx ty tz, rad for the rest; 14 or 17 values.
  sigma: [6., 6., 8., 0.06, 0.06, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2, 0.06,
          0.06, 0.06, 0.15]
  # Filter iterations a frame, 1 or more: 2 follows fast motion a frame sooner at about half the frame rate.
  iterations_per_frame: 1
  # Share of the particles also rated in the second view, 0..1 (1: all in both; 0.5: three quarters of the work).
  second_view_share: 0.5
init:
  # Annealed iterations on the frame where the hand is found, 0 or more (10: under a second on two cores).
  iterations: 10
  # While tracking, the palm detector looks every this many frames to catch an estimate that slid off; 0: never.
  palm_check_frames: 10
  # A best particle's cue mix below this (0..1) is a poor fit ...
  loss_quality: 0.25
  # ... as is its edge cue below this (0..1): the outline meets no image edges (a face, about 0.03) ...
  min_edge: 0.06
  # ... and this many poor fits in a row (1 or more) lose the hand: it is searched for again.
  loss_frames: 5
  # A frame whose skin lies farther or nearer than the estimate by more than this (mm, by stereo) is invalid; 0: off.
  max_depth_gap_mm: 20.
  # Frames (median) of the check that withholds a model larger or smaller than the hand; 0: off.
  size_check_frames: 3
rating:
  # lambda of eq. 5, above 0: larger makes the likelihood sharper.
  lambda: 150.
  # Weight of the edge cue in eq. 5, 0..1.
  weight_edge: 0.35
  # Weight of the area cue in eq. 5, 0..1.
  weight_area: 0.55
  # Weight of the collision cue in eq. 5, 0..1.
  weight_collision: 0.10
  # Weight of the stereo depth cue beside them while tracking, 0..1; 0: the paper's rating (no stereo matching).
  weight_depth: 0.2
  # Rate every row_step-th image row: 1, 2 or 4 (2: about 2/3 of the time, within 0.5 mm of 1).
  row_step: 2
cues:
  # Processing image width, pixels, 16 or more: each camera's frame is undistorted to this size.
  processing_width: 320
  # Processing image height, pixels, 16 or more.
  processing_height: 240
  # A tracked hand is rated at a size where its box covers about this many pixels (up to the processing size); 0: off.
  hand_pixel_budget: 9000
  # Skin prior (OpenCV HSV) hue from, 0..179; wraps through red when hue_lo > hue_hi.
  hue_lo: 172
  # Skin prior hue to, 0..179.
  hue_hi: 25
  # Skin prior saturation from, 0..255.
  sat_lo: 40
  # Skin prior saturation to, 0..255.
  sat_hi: 200
  # Skin prior value from, 0..255 (also bounds the learnt skin model).
  val_lo: 25
  # Skin prior value to, 0..255 (also bounds the learnt skin model).
  val_hi: 255
  # How far a well-fitted frame moves each camera's learnt skin colour toward its own, 0..1; 0: the prior alone.
  skin_learn_rate: 0.2
  # Cut the skin and edge images this far (mm) past the last palm where a bare forearm goes on; 0: no cut.
  wrist_cut_mm: 3
size:
  # Fit the hand's overall size while tracking (track --fit-hand): 1 on, 0 off (the model's size).
  fit: 0
  # Smallest size factor a fit may reach, above 0 and at most 1.
  lo: 0.75
  # Largest size factor a fit may reach, at least 1.
  hi: 1.35
  # Valid frames after which a fitted size is frozen, 0 or more (0: never).
  settle_frames: 60
  # Frames in a row withheld as a model larger or smaller than the hand before the size is fitted once; 0: never.
  auto_fit_frames: 5
shape:
  # Fit the hand's proportions (finger length, palm width and length, thumb) while tracking: 1 on, 0 off.
  fit: 1
  # Well-fitted frames the shape fit runs over before the shape is frozen, 0 or more.
  frames: 60
output:
  # One Euro filter on the robot joint angles: 1 on, 0 off.
  smoothing: 0
  # Its minimum cutoff, Hz, above 0: lower smooths more.
  min_cutoff_hz: 1.0
  # Its speed coefficient, 0 or more: higher lags less.
  beta: 0.05
  # Its derivative cutoff, Hz, above 0.
  d_cutoff_hz: 1.0
