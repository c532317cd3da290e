%YAML:1.0
---
# Allegro Hand (Wonik Robotics), right hand: 4 fingers x 4 joints, no little finger.
# Joint names and limits: tests/data/robot_hands/allegro/allegro_hand_right.urdf
# (dexsuite/dex-urdf @ 93505db3c0b29b4a80bd359048de7d39c9ea3218, robots/hands/allegro_hand,
# BSD licence; also listed in ../joint_summary.txt). The URDF's <limit lower upper> are in
# rad; here they are converted to degrees (rad * 180 / pi, rounded to 0.01 deg).
#
# Fingers (URDF origins of the first joints): joint_0-3 at y = +0.0435 is the index (next
# to the thumb, joint_12 at y = +0.019), joint_4-7 at y = 0 the middle, joint_8-11 at
# y = -0.0435 the ring. Our little finger has nowhere to go and is dropped.
# Per finger: joint_N.0 spreads (axis z), N+1 is the MCP, N+2 the PIP, N+3 the DIP (axis y).
# Signs: the flexion limits are mostly positive, so positive curls (as in our state); a
# positive turn about +z swings a bent finger toward +y, the thumb's side, so positive
# abduction also matches ours (read from the URDF axes, not tested on a real hand).
# Every Allegro joint has its own motor, so the DIP is commanded: coupled to the PIP with
# ratio 2/3, it reproduces our model's DIP = 2/3 PIP (paper IV.B) exactly.
#
# Thumb (joint_12-15) driven by the model's thumb DOF. The axes of the Allegro thumb do not
# match ours one to one, so the mapping is assumed: joint_12 the spread (36 deg at the model's
# zero thumb angles, less as thumb_cmc_flex swings it across the palm: gain -1), joint_13 the
# palmar tilt (thumb_cmc_abd, 18 deg at zero), joint_14 the MCP (thumb_mcp_flex, 10 deg) and
# joint_15 the IP (ip_ratio 1.1 times the MCP, 7 deg), clamped to the URDF limits. A fixed
# thumb holds those offsets.
name: allegro_hand_right
joints:
  # --- index
  # URDF joint_0.0: lower -0.47 upper 0.47 rad
  - name: joint_0.0
    source: index_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -26.93
    max_deg: 26.93
  # URDF joint_1.0: lower -0.196 upper 1.61 rad
  - name: joint_1.0
    source: index_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -11.23
    max_deg: 92.25
  # URDF joint_2.0: lower -0.174 upper 1.709 rad
  - name: joint_2.0
    source: index_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -9.97
    max_deg: 97.92
  # URDF joint_3.0: lower -0.227 upper 1.618 rad
  - name: joint_3.0
    coupled_to: joint_2.0
    coupling_ratio: 0.6666667
    min_deg: -13.01
    max_deg: 92.70
  # --- middle
  # URDF joint_4.0: lower -0.47 upper 0.47 rad
  - name: joint_4.0
    source: middle_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -26.93
    max_deg: 26.93
  # URDF joint_5.0: lower -0.196 upper 1.61 rad
  - name: joint_5.0
    source: middle_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -11.23
    max_deg: 92.25
  # URDF joint_6.0: lower -0.174 upper 1.709 rad
  - name: joint_6.0
    source: middle_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -9.97
    max_deg: 97.92
  # URDF joint_7.0: lower -0.227 upper 1.618 rad
  - name: joint_7.0
    coupled_to: joint_6.0
    coupling_ratio: 0.6666667
    min_deg: -13.01
    max_deg: 92.70
  # --- ring
  # URDF joint_8.0: lower -0.47 upper 0.47 rad
  - name: joint_8.0
    source: ring_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -26.93
    max_deg: 26.93
  # URDF joint_9.0: lower -0.196 upper 1.61 rad
  - name: joint_9.0
    source: ring_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -11.23
    max_deg: 92.25
  # URDF joint_10.0: lower -0.174 upper 1.709 rad
  - name: joint_10.0
    source: ring_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -9.97
    max_deg: 97.92
  # URDF joint_11.0: lower -0.227 upper 1.618 rad
  - name: joint_11.0
    coupled_to: joint_10.0
    coupling_ratio: 0.6666667
    min_deg: -13.01
    max_deg: 92.70
  # --- thumb (mapping assumed, see top)
  # URDF joint_12.0: lower 0.263 upper 1.396 rad
  - name: joint_12.0
    source: thumb_cmc_flex
    gain: -1.
    offset_deg: 36.
    min_deg: 15.07
    max_deg: 79.98
  # URDF joint_13.0: lower -0.105 upper 1.163 rad
  - name: joint_13.0
    source: thumb_cmc_abd
    gain: 1.
    offset_deg: 18.
    min_deg: -6.02
    max_deg: 66.63
  # URDF joint_14.0: lower -0.189 upper 1.644 rad
  - name: joint_14.0
    source: thumb_mcp_flex
    gain: 1.
    offset_deg: 10.
    min_deg: -10.83
    max_deg: 94.19
  # URDF joint_15.0: lower -0.162 upper 1.719 rad
  - name: joint_15.0
    source: thumb_mcp_flex
    gain: 1.1
    offset_deg: 7.
    min_deg: -9.28
    max_deg: 98.49
