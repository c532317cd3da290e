%YAML:1.0
---
# handtrack tracker defaults. A --config file may set any subset of these keys.
# A `hand:` section with `thumb: fixed` holds the thumb at rest (the paper's 14-DOF model) or
# `thumb: tracked` tracks it, whatever the hand file's thumb.mode says (track --thumb too).
filter:
  particles: 3000
  seed: 1
  # Diffusion per iteration, state order of DESIGN.md (mm for t, rad for the rest): the
  # paper's 14, then thumb CMC abduction, CMC flexion and MCP flexion.
  sigma: [6., 6., 8., 0.06, 0.06, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2, 0.06, 0.2, 0.06,
          0.06, 0.06, 0.15]
  # partitioned (paper IV.E) or factored (plain resampling, for comparison)
  resampling: partitioned
  pose_fraction: 0.5
  # The tracked thumb is searched with the fingers (set 2); thumb_share > 0 gives it a set of
  # its own (that share of set 2, the fingers and thumb each drawn by weight with the rest at
  # the mean): measured worse on the sweep (perf/RESULTS.md).
  thumb_share: 0.
  # Share of set 2 that draws each finger and the thumb from a particle of its own, by
  # weight; the rest draw all five from one particle (the paper's). Where the fingers are seen
  # apart the weight is nearly a product over them, so a finger that fits is kept though its
  # particle's others did not; on a fist, where they hide one another, it is not. While a size
  # is being fitted all draw as the paper. Over filter seeds 1-4, 0.5 (with the wait below) was
  # 0.04-0.78 mm better on six of eight synthetic sequences (T1n 6.15 -> 5.37, S7c 8.28 ->
  # 7.71), the same on D2n, 0.6 worse on the moving sweep S7cn, at the same frame rate; 0 is
  # the paper's filter (perf/RESULTS.md).
  per_finger_draws: 0.5
  # Frames fitted well in a row (no poor fit) before those draws begin, after the hand is
  # found or a poor fit: a pose still settling is drawn whole. 3 failed a test of a hand found
  # again after a loss (perf/RESULTS.md).
  per_finger_after_fitted: 10
  # Share of its way back to rest the tracked thumb's particles go each iteration before
  # diffusion: in front of the palm the thumb barely changes the silhouette, and a free random
  # walk there drifts until it explains the fingers' pixels (perf/RESULTS.md).
  thumb_return: 0.1
  # The tracked thumb's sigma may follow its pace: how far its estimate moved from the first to
  # the last of the last thumb_pace_frames frames, in sigmas a frame (RMS over its three DOF),
  # over thumb_pace_full, between thumb_pace_floor and 1. A thumb searched at its full sigma
  # while it rests shakes every finger's selection. Over filter seeds 1-4, 20 frames made the
  # four synthetic sequences with a thumb at rest 0.59-0.76 mm better (T1 4.39 -> 3.69) and the
  # four with a moving one 0.04 better to 0.18 worse (their thumbs up to 1.3 worse), but the
  # real STB frame 0.55 worse on every seed (a thumb the model fits badly, held where it is):
  # 0, off (perf/RESULTS.md). 20 suits a user whose thumb mostly rests.
  thumb_pace_frames: 0
  thumb_pace_full: 0.1
  thumb_pace_floor: 0.35
  # Share of the particles whose thumb moves (diffused, drawn toward rest) in an iteration
  # while tracking; the others keep theirs. 0.6 was 0.6-0.9 mm better on the transitions and
  # 0.3-0.6 mm worse on the sweep, whose thumb never rests (perf/RESULTS.md): 1 by default.
  thumb_move_share: 1.
  # Share of the finger-searching particles whose thumb jumps back to rest while tracking,
  # so a thumb come to rest is found again at once. 0.15 took 0.4-1.5 mm off the thumbs at
  # rest and T1n, but cost 0.5-1.3 mm on the moving sweep and D2n with more wrong poses
  # called valid (perf/RESULTS.md): 0, off.
  thumb_rest_jump: 0.
  # Share of them whose thumb is redrawn anywhere in its range (all three DOF), once
  # per_finger_after_fitted frames have been fitted well since the hand was found and while no
  # size is being fitted: a thumb swinging across the palm in a few frames is otherwise
  # followed by bending its MCP, a pose that fits nearly as well and that diffusion does not
  # leave. Over filter seeds 1-4, 0.1 took
  # the moving thumbs' tips from 2.32 / 1.69 / 1.38 / 1.15 to 1.81 / 1.10 / 1.04 / 0.97 times
  # the index tip's (T1n, T3n, D2n, S7cn), the eight synthetic sequences summed 36.16 -> 35.99
  # mm, the real STB frame the same, at the same frame rate (perf/RESULTS.md).
  thumb_jump_fraction: 0.1
  # One iteration a frame is the real-time trade on two cores (perf/RESULTS.md); two
  # (config/tracker_accurate.yml, which also rates every row) follow a fast closing or
  # opening of the hand a frame or two sooner, at about a third of the frame rate.
  iterations_per_frame: 1
  # A second iteration on a frame whose best cue mix falls this far below the recent frames'
  # (their exponential average): 0.01 was 0.4-2 mm better on six of eight synthetic
  # sequences for 9-20 % of the frame rate (perf/RESULTS.md), which the two-core budget
  # cannot spare. 0: never.
  extra_iteration_drop: 0.
  finger_jump_fraction: 0.1
  # Share of them that redraw all four flexions together (a whole hand closing or opening).
  hand_jump_fraction: 0.05
  # Share of particles moved by the last frame's motion before diffusion, so steady motion
  # is followed without lag; the rest cover a stop or a turn.
  velocity_fraction: 0.5
  interleave_views: 0
  # Second-view cascade: every particle is rated in one view (left and right taking turns),
  # the best half by it also in the other; the rest keep their one view's rating, moved by
  # the median change the second view made to the others. Three quarters of the rating work
  # for accuracy within 0.3 mm of rating every particle in both views (perf/RESULTS.md);
  # 1 rates all in both.
  second_view_share: 0.5
  # Rounds of a pattern search on the likelihood from the weighted mean, for the estimate
  # reported (the filter goes on from its mean), each DOF first moved refine_step sigmas.
  # 5 rounds were 0.04-0.55 mm better on six synthetic sequences, rendered from this model,
  # for 7 % of the run's time, and 2.2 mm worse on the real STB frame, whose hand is not
  # the model: the likelihood's optimum is off where the model is (perf/RESULTS.md). 0: off.
  refine_rounds: 0
  refine_step: 1.0
init:
  min_blob_pixels: 150
  # Annealed iterations on the frame where the hand is found, at cues.search_scale: ten at
  # half size give the first estimate in under a second on two cores (40 at the full size
  # took 5-6 s) and track as accurately after it (perf/RESULTS.md); eight were too few to
  # find a hand again reliably.
  iterations: 10
  # The second-view cascade's share in those iterations (filter.second_view_share): a
  # quarter found the hand about 100 ms sooner but left the fingers off for many frames after
  # (perf/RESULTS.md).
  second_view_share: 0.5
  # The tracked thumb is held at rest for this share of those iterations: searched from the
  # first, its three DOF trade against the hand's orientation (perf/RESULTS.md).
  thumb_from: 0.5
  sigma_scale: 3.0
  # Annealing (as in Deutscher's annealed particle filter): the first iterations on a new
  # hand use a softer likelihood, so particles do not collapse onto a wrong pose.
  lambda_scale: 0.25
  palm_centre_depth_mm: 10.
  # While a hand is tracked, the palm detector looks every this many frames (frames; 0: only
  # while no hand is tracked): a palm seen in both views away from the estimate's is where
  # the hand is, and it is found there again (the estimate had slid onto the arm).
  palm_check_frames: 10
  loss_quality: 0.25
  # A best particle whose edge cue is below min_edge explains no image edge: the model was
  # fitted to a smooth skin blob (a face: about 0.03), not a hand (0.10 and more measured).
  min_edge: 0.06
  loss_frames: 5
  # A frame whose skin stands more than this farther or nearer than the estimate (by the
  # two views' disparities) is invalid but the hand not lost: a model larger or smaller than
  # the user's hand fits each view at the wrong depth (track --fit-hand fits the size).
  max_depth_gap_mm: 20.
  # A model larger than the hand curls its fingers and stands a little behind the skin, with
  # part of it off the skin; a smaller one stands in front, and the skin goes on past its
  # outline. Each sign alone also comes from a ragged mask or a moving finger; both together,
  # as the median of the last size_check_frames frames, withhold the frame (invalid, not
  # lost). On the synthetic sequences of perf/RESULTS.md: frames over 25 mm called valid
  # 13.8 % -> 0.3 %, frames under 15 mm withheld 0.5 %. 0 frames: off.
  size_check_frames: 3
  min_on_skin: 0.87
  far_gap_mm: 5.
  max_skin_beyond: 0.25
  near_gap_mm: 8.
  # Where the depth cue rated the frame it holds the model at the skin's stereo depth, so the
  # gap says nothing of the size there: the outline alone decides (a model 15 % too large
  # lies 0.73-0.79 on skin, one too small leaves 0.28-0.82 of the shell skin; the right size
  # 0.88-0.97 and up to 0.31, a poorly fitted pose less on skin), where the model's image
  # has held_min_pixels (a small one's outline is too ragged: up to 0.5 of its shell on skin
  # at the right size).
  held_min_on_skin: 0.82
  held_max_skin_beyond: 0.25
  held_min_pixels: 1500.
rating:
  lambda: 150.
  weight_edge: 0.35
  weight_area: 0.55
  weight_collision: 0.10
  # The depth cue (beyond the paper; stereo_matching.hpp): the skin's stereo depth, matched
  # about the tracked hand, against the model's surface depth where both are seen, each
  # pixel's difference capped at depth_cap_mm. Weighted beside the three above while a hand
  # is tracked. 0: off (the paper's rating; no matching is done). Matched on side-by-side
  # pairs (either way round, or one camera above the other); a converging pair tracks
  # without it, said once.
  weight_depth: 0.2
  depth_cap_mm: 15.
  edge_depth_gap_mm: 12.
  # Rate every row_step-th image row (1, 2 or 4); the lattice's vertical neighbours are
  # row_step rows apart. 2 rates half the rows in about 2/3 of the time; with 3000
  # particles it measured within 0.5 mm of every row, better on some sequences, worse on
  # others (perf/RESULTS.md).
  row_step: 2
  collision_tolerance_mm: 1.5
  collision_scale_mm: 10.
cues:
  processing_width: 320
  processing_height: 240
  # Pixel budget: a tracked hand is rated at the processing size scaled (in sixteenths) so
  # that its box covers about this many pixels, never more than the processing size: a hand
  # at 300 mm then costs about what one at 600 mm does. 9000 is an open hand at about 520 mm
  # (the synthetic sequences' 450 mm hand is rated at about 270 x 200). 0: always the full
  # processing size.
  hand_pixel_budget: 9000
  budget_min_scale: 0.25
  budget_max_scale: 1.0
  # A hand being found (and the annealing after it) is seen at this share of the size.
  search_scale: 0.5
  # The depth cue's stereo matching (OpenCV's semi-global block matching) about the
  # tracked hand: its block (odd, pixels), uniqueness ratio (percent), the lattice the depth
  # is kept on (every stride-th pixel and row), and how far (mm) beyond the hand's joints
  # the depths searched reach.
  stereo_block_size: 5
  stereo_uniqueness: 5
  stereo_stride: 4
  stereo_margin_mm: 60.
  # The skin model's prior, the paper's fixed box in OpenCV HSV: hue 0..179 (wraps through
  # red when hue_lo > hue_hi), sat and val 0..255. val_lo and val_hi also bound the learnt
  # model (too dark or too bright a pixel has no reliable colour).
  hue_lo: 172
  hue_hi: 25
  sat_lo: 40
  sat_hi: 200
  val_lo: 25
  val_hi: 255
  # How far one well-fitted frame (or a palm the palm detector found in both views) moves
  # each camera's learnt skin colour toward its own, 0..1; 0 keeps the fixed box.
  skin_learn_rate: 0.2
  morphology_radius: 1
  edge_mask_dilation: 2
  # Cut the skin and edge images this far (mm) past the last estimate's palm, across the
  # hand's axis, so a bare forearm cannot pull the model along it (wrist_cut.hpp): 0 is off.
  # Only where the skin goes on past the line for wrist_cut_min_forearm_mm (a bare forearm;
  # a sleeve stops it): cutting always also cut off the real palm of an estimate slid toward
  # the fingers and held it there. Sleeved sequences are unchanged by it. 3 mm, not 15: the
  # cut follows the estimate, and 15 mm let it slide up the real clip's bare forearm (median
  # 35.8 -> 24.4 mm from MediaPipe-stereo; renders with a forearm within 0.3 mm, perf/RESULTS.md).
  # A 20 mm band before the line counts for no model (half its skin kept), so the wider
  # forearm cannot hold a model back from the fingers; on a palm check's frame the line is
  # at the palm the detector found.
  wrist_cut_mm: 3
  wrist_cut_min_forearm_mm: 60
  wrist_cut_min_foreshortening: 0.6
size:
  # Fit the user's hand size (`track --fit-hand`): each particle carries a size factor, the
  # hand model scaled about the wrist, diffused and resampled with the global pose; frozen
  # after settle_frames valid frames, so a fist, whose finger lengths are hidden, cannot
  # shrink it. Off (the model's size, as in the paper) by default: a bare forearm in view
  # and the real STB frame still grow the model (a hand closing right after being found
  # did too); a hand 15 % smaller or larger is tracked at 7-11 mm instead of 19-33 mm
  # (perf/RESULTS.md). Fit once with a sleeve on and the hand open in view, --save-hand the
  # result and track with --hand.
  fit: 0
  sigma: 0.02
  # The sizes a fit begins with: spread about the model's by initial_spread, except where
  # the size check began the fit to grow the model: drawn evenly from its size up to hi.
  initial_spread: 0.08
  lo: 0.75
  hi: 1.35
  settle_frames: 60
  # Without fit: after this many frames in a row withheld by the depth or size check as a
  # model larger (or smaller) than the hand, the hand is found again with the fit on (once),
  # the size kept below (above) the model's. 0: never.
  # A --hand file with a fitted size, and --hand-scale, switch it off.
  auto_fit_frames: 5
  # Whether a model smaller than the hand is grown so: only frames where neither view shows
  # a bare forearm past the wrist count (the wrist cut's test, cues.wrist_cut_min_forearm_mm),
  # because a forearm looks like a larger hand and a fit let grow follows it up the arm.
  # With the wrist cut off, or made on every frame, such a model is only withheld.
  auto_fit_larger: 1
  # While the size is fitted, a frame whose best cue mix fell this far behind the recent
  # frames' gets a second iteration (as filter.extra_iteration_drop, for those frames only).
  fitting_extra_iteration_drop: 0.01
shape:
  # Fit the user's hand's proportions while tracking (shape_fit.hpp): finger length, palm
  # width, palm length and thumb length as factors of the hand file's. On each of the first
  # `frames` frames fitted well (after filter.per_finger_after_fitted in a row) every factor
  # is probed a step up and down, each probed shape posed by its own `rounds`-round search
  # from the estimate (refinement.hpp). A factor moves a step where its probes' mean gain in
  # log likelihood, since it last moved, stands `margin` standard errors above 0 (the surest
  # one a frame); when the fit has run its frames each factor is set where the parabola
  # through its probes peaks, and the shape is frozen; a hand found again after 90 frames
  # without a valid estimate is fitted again from there. A --hand file with a fitted shape
  # (or --hand-shape) switches it off. Measured (perf/RESULTS.md, "Hands of other proportions, each shape
  # posed by its own search"): nine hands of other proportions 0.6 mm better on average,
  # the model's own within 0.4 mm, the STB hand 0.7 mm better, the real clip's median 1.1
  # mm nearer MediaPipe-stereo with more frames valid.
  fit: 1
  frames: 60
  step: 0.03
  lo: 0.8
  hi: 1.2
  rounds: 3
  margin: 2.5
output:
  # One Euro filter (Casiez et al. 2012) on the robot joint angles, so jitter does not reach
  # the motors: 1 to switch it on. Lower min_cutoff_hz smooths more; higher beta lags less.
  smoothing: 0
  min_cutoff_hz: 1.0
  beta: 0.05
  d_cutoff_hz: 1.0
