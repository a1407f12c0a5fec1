# The YCB preset of the clutter protocol: three categories of scanned YCB objects (the last of
# each is held out of training), mug and bowl as clutter. Use with
#   cadon-viz generate --meshes ../shared/meshes/ycb --categories scripts/ycb_categories.yaml
categories:
  can: [master_chef_can, tomato_soup_can, tuna_fish_can]
  box: [cracker_box, sugar_box, pudding_box]
  fruit: [apple, orange, lemon]
distractors: [mug, bowl]
