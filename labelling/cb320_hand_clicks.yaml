# Hand-placed from scratch on labelling/cb320's dataset (320x240), without the simulation's
# labels: lid centres of cans whose lid faces the camera, recognised by the pull tab, at the
# centre of the lid's ellipse as read off a crop enlarged 6x with a 5-pixel grid.
# labelling/label_demo.py clicks each of them in the browser.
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
