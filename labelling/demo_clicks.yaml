# Where the keypoints of the hand-labelled demo benchmark are, decided by looking at the
# images (160x120, viewed enlarged with a pixel grid); scripts/label_demo.py clicks each
# of them in the browser. Only keypoints that could be placed with confidence are listed:
# ends of a can whose lid faces the camera, mug rims and handles where the handle shows
# which way the mug points, and book corners whose names the cover's print makes certain.
# scene -> frame -> object id -> keypoint -> [u, v] (visible) or [u, v, occluded]
clutter_000:
  0:
    2: {lid_center: [70.0, 57.0]}                    # can_04 lying, lid towards us
    1:                                               # book_03, upside down, cover up
      bottom_front_right_corner: [91.5, 60.5]
      bottom_front_left_corner: [140.3, 61.5]
clutter_001:
  0:
    2:                                               # mug_04 upright, handle right
      rim_opposite_handle: [67.6, 54.5]
      rim_handle_side: [86.8, 54.0]
      rim_front: [77.2, 62.0]
      rim_back: [77.2, 46.2]
      handle_outer: [89.8, 55.0]
      inside_bottom: [77.0, 58.5]
    4: {lid_center: [103.3, 50.5]}                   # can_01 upright
    3: {lid_center: [120.0, 84.5]}                   # can_04 lying
clutter_002:
  0:
    3:                                               # mug_04 upside down, handle left
      bottom_center: [85.0, 21.0]
      handle_outer: [71.2, 27.5]
    1: {lid_center: [82.0, 52.0]}                    # can_03 upright
