# Second pass, made after comparing the first pass with the simulated keypoints
# (labelling/demo/comparison_first_pass.json): the red can of clutter_001 stands upside
# down, so the grey disc first taken for its lid is its bottom. Nothing else was changed:
# the other differences are placement, not naming, mistakes.
clutter_001:
  0:
    4: {lid_center: delete, bottom_center: [103.3, 50.5]}
