%YAML:1.0
---
# Gifu Hand III (Dainichi Co. Ltd.), the robot hand the paper drives (Fig. 1).
# Confirmed by a public source (Mouri, Kawasaki et al., "Anthropomorphic Robot Hand: Gifu
# Hand III", ICCAS 2002): 5 fingers, 20 joints, 16 DOF. Not confirmed, assumed here: the
# split of 4 joints / 4 DOF for the thumb and 4 joints / 3 DOF for each other finger, with
# J4 coupled to J3. No public URDF or joint-range table was found, so EVERY range below is
# assumed (see tests/data/README.md); measure the real hand before trusting them.
#
# Per finger: J1 abduction, J2 MCP flexion, J3 PIP flexion, J4 DIP (mechanically coupled).
# Our model bends MCP = PIP (paper IV.B), so J2 and J3 both follow the finger's flexion.
# Signs (assumed): positive flexion curls toward the palm and positive abduction moves the
# finger toward the thumb, as in our state. gain 1, offset 0: the robot's zero is taken to
# be the straight, unspread finger, like the model's.
#
# J4 coupling_ratio 1 (judgement): J4 has no motor of its own, so this value is not a
# command but a report of where the linkage puts the last joint; it should carry the
# linkage's ratio, not our model's DIP = 2/3 PIP (a human-hand prior the robot cannot
# follow). A four-bar linkage of this kind is taken to be close to 1:1 (assumed, not
# confirmed); put the measured ratio here once it is known.
#
# Thumb: driven by the model's three thumb DOF (config/hand_default.yml), the offsets putting
# the model's zero-angle thumb (thumb.points) where the fixed thumb was held before. Assumed
# axis meaning: J1 turns the thumb toward the palm (thumb_cmc_abd; the metacarpal leaves the
# palm plane by 18 deg at zero), J2 spreads it from the fingers (36 deg at zero; the model's
# thumb_cmc_flex swings it across the palm, so gain -1), J3 bends the MCP (thumb_mcp_flex,
# 10 deg at zero), J4 the IP joint, which our model bends ip_ratio (1.1) times the MCP (7 deg
# at zero). With the thumb fixed (`--thumb fixed`) the state holds the rest angles (0), so the
# four joints hold those offsets, as before.
name: gifu_hand3
joints:
  # range assumed: thumb rotation toward the palm, 0 (in the palm plane) to 90 (fully opposed)
  - name: thumb_J1
    source: thumb_cmc_abd
    gain: 1.
    offset_deg: 18.
    min_deg: 0.
    max_deg: 90.
  # range assumed: thumb spread from the index, a human CMC's 0 to 90
  - name: thumb_J2
    source: thumb_cmc_flex
    gain: -1.
    offset_deg: 36.
    min_deg: 0.
    max_deg: 90.
  # range assumed: a human thumb MCP bends about 0 to 60, a servo joint taken to reach 90
  - name: thumb_J3
    source: thumb_mcp_flex
    gain: 1.
    offset_deg: 10.
    min_deg: 0.
    max_deg: 90.
  # range assumed: a human thumb IP bends about 0 to 80, taken as 0 to 90
  - name: thumb_J4
    source: thumb_mcp_flex
    gain: 1.1
    offset_deg: 7.
    min_deg: 0.
    max_deg: 90.
  # --- index
  # range assumed: a human finger spreads about +-20 deg (our model: +-0.35 rad)
  - name: index_J1
    source: index_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -20.
    max_deg: 20.
  # range assumed: a human MCP flexes 0 to 90 deg with slight hyperextension
  - name: index_J2
    source: index_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -10.
    max_deg: 90.
  # range assumed: a human PIP flexes 0 to about 100 deg; no hyperextension, capped at 90
  - name: index_J3
    source: index_flex
    gain: 1.
    offset_deg: 0.
    min_deg: 0.
    max_deg: 90.
  # range assumed: as J3, which it follows through the linkage (ratio assumed 1, see top)
  - name: index_J4
    coupled_to: index_J3
    coupling_ratio: 1.
    min_deg: 0.
    max_deg: 90.
  # --- middle
  # range assumed: a human finger spreads about +-20 deg (our model: +-0.35 rad)
  - name: middle_J1
    source: middle_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -20.
    max_deg: 20.
  # range assumed: a human MCP flexes 0 to 90 deg with slight hyperextension
  - name: middle_J2
    source: middle_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -10.
    max_deg: 90.
  # range assumed: a human PIP flexes 0 to about 100 deg; no hyperextension, capped at 90
  - name: middle_J3
    source: middle_flex
    gain: 1.
    offset_deg: 0.
    min_deg: 0.
    max_deg: 90.
  # range assumed: as J3, which it follows through the linkage (ratio assumed 1, see top)
  - name: middle_J4
    coupled_to: middle_J3
    coupling_ratio: 1.
    min_deg: 0.
    max_deg: 90.
  # --- ring
  # range assumed: a human finger spreads about +-20 deg (our model: +-0.35 rad)
  - name: ring_J1
    source: ring_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -20.
    max_deg: 20.
  # range assumed: a human MCP flexes 0 to 90 deg with slight hyperextension
  - name: ring_J2
    source: ring_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -10.
    max_deg: 90.
  # range assumed: a human PIP flexes 0 to about 100 deg; no hyperextension, capped at 90
  - name: ring_J3
    source: ring_flex
    gain: 1.
    offset_deg: 0.
    min_deg: 0.
    max_deg: 90.
  # range assumed: as J3, which it follows through the linkage (ratio assumed 1, see top)
  - name: ring_J4
    coupled_to: ring_J3
    coupling_ratio: 1.
    min_deg: 0.
    max_deg: 90.
  # --- little
  # range assumed: a human finger spreads about +-20 deg (our model: +-0.35 rad)
  - name: little_J1
    source: little_abd
    gain: 1.
    offset_deg: 0.
    min_deg: -20.
    max_deg: 20.
  # range assumed: a human MCP flexes 0 to 90 deg with slight hyperextension
  - name: little_J2
    source: little_flex
    gain: 1.
    offset_deg: 0.
    min_deg: -10.
    max_deg: 90.
  # range assumed: a human PIP flexes 0 to about 100 deg; no hyperextension, capped at 90
  - name: little_J3
    source: little_flex
    gain: 1.
    offset_deg: 0.
    min_deg: 0.
    max_deg: 90.
  # range assumed: as J3, which it follows through the linkage (ratio assumed 1, see top)
  - name: little_J4
    coupled_to: little_J3
    coupling_ratio: 1.
    min_deg: 0.
    max_deg: 90.
