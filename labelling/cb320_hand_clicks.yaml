# Hand-placed from scratch on labelling/cb320's dataset (320x240), without the simulation's
# labels; scripts/label_demo.py clicks each of them in the browser.
#
# Lid centres (the first 7): cans whose lid faces the camera, recognised by the pull tab, at
# the centre of the lid's ellipse as read off a crop enlarged 6x with a 5-pixel grid.
#
# Book corners (the rest): the corners of the front cover (or, for seq_017_book_01, the
# back) where the cover's print names them: the title box is at the head, the author at
# the tail, and on the front cover the spine is on the left when the title reads upright
# (on the back, on the right). Each position is the vertex of the cover's coloured region
# as read off 25x25-pixel windows enlarged 12x with every 5th coordinate written
# (scripts/crops.py objects / corners / zoom; the windows are placed at the corners of
# the object's outline in the instance mask), then checked with a cross drawn at the
# position on a 15x15 window and moved by eye where the cross was off the vertex (17 of
# the 43, by 0.3 to 1 px).
#
# scene -> frame -> object id -> keypoint -> [u, v]
clutter_000:
  0:
    3: {lid_center: [240.2, 117.8]}
clutter_002:
  0:
    4: {lid_center: [145.4, 75.8]}
    5: {lid_center: [130.7, 149.2]}
clutter_004:
  0:
    5: {lid_center: [82.0, 78.3]}
clutter_006:
  0:
    4: {lid_center: [145.0, 146.3]}
clutter_008:
  0:
    4: {lid_center: [80.8, 107.5]}
clutter_009:
  0:
    2: {lid_center: [153.2, 174.5]}
test_001_book_05:
  0:
    1:
      top_front_left_corner: [179.6, 51.6]
      top_front_right_corner: [235.5, 115.0]
      bottom_front_right_corner: [133.7, 190.8]
      bottom_front_left_corner: [81.6, 113.0]
  12:
    1:
      top_front_left_corner: [88.0, 63.0]
      top_front_right_corner: [190.0, 47.7]
      bottom_front_right_corner: [251.4, 176.2]
      bottom_front_left_corner: [114.0, 210.3]
test_003_book_05:
  0:
    1:
      bottom_front_left_corner: [75.8, 90.9]
      top_front_left_corner: [207.3, 58.6]
      top_front_right_corner: [236.6, 155.0]
      bottom_front_right_corner: [94.2, 189.7]
test_005_book_05:
  0:
    1:
      bottom_front_right_corner: [129.6, 83.0]
      bottom_front_left_corner: [210.6, 95.8]
      top_front_left_corner: [205.3, 179.8]
      top_front_right_corner: [80.6, 155.0]
  12:
    1:
      bottom_front_left_corner: [142.0, 47.6]
      top_front_left_corner: [242.0, 120.0]
      top_front_right_corner: [181.3, 196.6]
      bottom_front_right_corner: [78.7, 109.3]
test_007_book_05:
  0:
    1:
      bottom_front_right_corner: [130.3, 26.0]
      bottom_front_left_corner: [249.6, 58.0]
      top_front_right_corner: [54.6, 187.0]
  12:
    1:
      bottom_front_right_corner: [134.8, 72.7]
      bottom_front_left_corner: [210.3, 86.8]
      top_front_left_corner: [190.5, 169.0]
      top_front_right_corner: [88.0, 148.3]
seq_001_book_01:
  0:
    1:
      bottom_front_left_corner: [93.8, 70.8]
      top_front_left_corner: [232.4, 77.4]
      top_front_right_corner: [246.3, 160.0]
      bottom_front_right_corner: [79.3, 154.4]
seq_003_book_02:
  0:
    1:
      top_front_right_corner: [53.6, 82.7]
      bottom_front_right_corner: [252.7, 104.9]
      bottom_front_left_corner: [228.6, 166.7]
      top_front_left_corner: [83.3, 147.6]
seq_017_book_01:
  0:
    1:
      bottom_back_left_corner: [162.5, 41.6]
seq_025_book_01:
  0:
    1:
      bottom_front_right_corner: [66.7, 88.0]
      bottom_front_left_corner: [149.3, 51.6]
      top_front_left_corner: [247.7, 145.0]
      top_front_right_corner: [150.5, 211.5]
clutter_003:
  0:
    3:
      top_front_left_corner: [211.4, 25.9]
      top_front_right_corner: [306.9, 30.2]
      bottom_front_left_corner: [200.3, 139.2]
