%YAML:1.0
---
# handtrack hand model: an average adult right hand (palm about 84 mm wide at the knuckles,
# middle finger 93 mm from MCP to tip), made only of truncated cones.
# Hand frame: origin at the wrist, fingers along -y, thumb toward +x, palm facing -z.
# Units: mm and rad. `scale` multiplies every length, radius and point.
side: right
scale: 1.0
# Limits of the global pose (wrist position in the left camera frame; rotation vector).
translation_lo: [-400., -400., 150.]
translation_hi: [400., 400., 1500.]
rotation_limit: 3.14159
fingers:
  # mcp: the knuckle; palm_base: where this finger's palm cone starts near the wrist;
  # splay: direction of the straight finger in the palm plane (+ toward the thumb);
  # lengths: proximal, middle, distal phalanx; radii: at MCP, PIP, DIP and tip.
  - name: index
    mcp: [30., -86., 0.]
    palm_base: [17., -6., 0.]
    palm_radii: [12., 11.5]
    splay: 0.06
    lengths: [42., 25., 18.]
    radii: [9.4, 8.5, 7.6, 6.8]
    rest_flex: 0.08
    flex_limits: [-0.25, 1.45]
    abd_limits: [-0.35, 0.35]
  - name: middle
    mcp: [10., -91., 0.]
    palm_base: [6., -7., 0.]
    palm_radii: [12., 11.5]
    splay: 0.0
    lengths: [45., 28., 20.]
    radii: [9.6, 8.7, 7.8, 7.0]
    rest_flex: 0.08
    flex_limits: [-0.25, 1.45]
    abd_limits: [-0.3, 0.3]
  - name: ring
    mcp: [-10., -88., 0.]
    palm_base: [-6., -7., 0.]
    palm_radii: [12., 11.]
    splay: -0.06
    lengths: [42., 27., 19.]
    radii: [9.2, 8.3, 7.5, 6.7]
    rest_flex: 0.08
    flex_limits: [-0.25, 1.45]
    abd_limits: [-0.3, 0.3]
  - name: little
    mcp: [-31., -79., 0.]
    palm_base: [-16., -6., 0.]
    palm_radii: [11.5, 10.5]
    splay: -0.14
    lengths: [33., 20., 18.]
    radii: [8.2, 7.4, 6.6, 5.9]
    rest_flex: 0.08
    flex_limits: [-0.25, 1.45]
    abd_limits: [-0.35, 0.35]
# The thumb: CMC, MCP, IP, tip at zero thumb angles, a relaxed, slightly opposed posture (the
# paper's fixed thumb, IV.B). Its three DOF turn it from there (state order of DESIGN.md):
# cmc_abd lifts the chain off the palm (toward -z, about the palm-plane axis across the
# metacarpal), cmc_flex swings it across the palm toward the little finger (about the palm's
# normal), mcp_flex bends both phalanges toward flex_toward, the IP joint ip_ratio times as
# far. mode: fixed holds it at `rest` (the paper's 14-DOF model).
thumb:
  points: [[22., -18., -6.], [47., -52., -20.], [60., -79., -30.], [68., -102., -37.]]
  radii: [11., 9.6, 8.6, 7.6]
  mode: tracked
  rest: [0., 0., 0.]
  cmc_abd_limits: [-0.35, 0.7]
  cmc_flex_limits: [-0.5, 0.8]
  mcp_flex_limits: [-0.2, 1.1]
  ip_ratio: 1.1
  flex_toward: [-1., 0., 0.3]
