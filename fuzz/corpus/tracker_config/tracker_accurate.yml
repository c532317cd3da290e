%YAML:1.0
---
# For recorded sequences, where every frame is tracked however long it takes: two filter
# iterations a frame and every image row rated. About a third of the default's frame rate;
# 0.3-1.3 mm closer on the synthetic sequences (README, Accuracy). Use with
# --config config/tracker_accurate.yml.
filter:
  iterations_per_frame: 2
  # Every particle rated in both views.
  second_view_share: 1
rating:
  row_step: 1
cues:
  # Every tracked frame at the full processing size (no pixel budget).
  hand_pixel_budget: 0
