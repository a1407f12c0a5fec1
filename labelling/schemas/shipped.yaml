# Keypoints of the shipped procedural categories, named exactly as the simulator defines
# them (cadon_viz/sim/objects.py; each scene's processed/ground_truth/keypoints.yaml).
# Canonical frames: z up the object's axis (can, mug) or out of the front cover (book).
name: shipped
categories:
  - name: can
    keypoints: [top_rim_front, top_rim_back, lid_center, bottom_rim_front, bottom_center,
                label_front, label_back, label_left]
    skeleton:
      - [top_rim_front, top_rim_back]
      - [top_rim_front, bottom_rim_front]
      - [lid_center, bottom_center]
      - [label_front, label_left]
      - [label_left, label_back]
  - name: book
    keypoints: [top_front_left_corner, top_front_right_corner, bottom_front_left_corner,
                bottom_front_right_corner, top_back_left_corner, bottom_back_left_corner,
                spine_middle, cover_center, back_center, fore_edge_middle]
    skeleton:
      - [top_front_left_corner, top_front_right_corner]
      - [top_front_right_corner, bottom_front_right_corner]
      - [bottom_front_right_corner, bottom_front_left_corner]
      - [bottom_front_left_corner, top_front_left_corner]
      - [top_front_left_corner, top_back_left_corner]
      - [bottom_front_left_corner, bottom_back_left_corner]
      - [top_back_left_corner, bottom_back_left_corner]
  - name: mug
    keypoints: [handle_top, handle_bottom, handle_outer, rim_opposite_handle, rim_handle_side,
                rim_front, rim_back, inside_bottom, bottom_center]
    skeleton:
      - [rim_front, rim_handle_side]
      - [rim_handle_side, rim_back]
      - [rim_back, rim_opposite_handle]
      - [rim_opposite_handle, rim_front]
      - [handle_top, handle_outer]
      - [handle_outer, handle_bottom]
      - [inside_bottom, bottom_center]
