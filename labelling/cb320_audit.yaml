# Verdicts by eye on a random sample of cb320's visible simulation proposals, given in the
# browser by scripts/review_bench.py --audit (before its rules). The sample: 50
# multi-object and 50 single-object proposals marked visible, drawn with seed 16 by
# `scripts/crops.py audit --dataset data/cb320 --n 100 --out /tmp/audit`, which shows
# each enlarged (the whole object, and 24x24 pixels at 9x with a 5-pixel grid) with a ring
# around the proposal. Judged: does the point sit on the named part? Corners and edges
# of books were named from the cover print (title box at the head, spine on the left of
# the front cover). Policy: move only where another position >= 2 px away could be named
# with certainty, delete where the point is not on the named part; otherwise accept.
verdicts:
- scene: clutter_006
  frame: 9
  object_id: 2
  name: spine_middle
  object: book_03
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 6
  object_id: 5
  name: bottom_center
  object: can_05
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 9
  object_id: 3
  name: top_front_right_corner
  object: book_04
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 3
  object_id: 2
  name: top_front_left_corner
  object: book_02
  kind: multi
  verdict: accept
- scene: clutter_007
  frame: 9
  object_id: 3
  name: bottom_front_right_corner
  object: book_04
  kind: multi
  verdict: accept
  note: on a faint edge of the cream book against a similar background; the corner cannot be told apart
    from the edge by eye, nothing contradicts it
- scene: clutter_004
  frame: 3
  object_id: 3
  name: top_front_right_corner
  object: book_05
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 3
  object_id: 3
  name: cover_center
  object: book_04
  kind: multi
  verdict: accept
- scene: clutter_000
  frame: 0
  object_id: 1
  name: top_front_right_corner
  object: book_05
  kind: multi
  verdict: accept
  note: about 1.5 px below the black cover's corner, on the page-edge band; within 2 px
- scene: clutter_007
  frame: 6
  object_id: 3
  name: top_front_left_corner
  object: book_04
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 9
  object_id: 5
  name: label_front
  object: can_02
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 6
  object_id: 2
  name: lid_center
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 3
  object_id: 2
  name: lid_center
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_000
  frame: 0
  object_id: 3
  name: lid_center
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 6
  object_id: 2
  name: spine_middle
  object: book_02
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 6
  object_id: 4
  name: back_center
  object: book_04
  kind: multi
  verdict: accept
  note: book seen nearly edge-on; the back is a narrow strip and the point is on it
- scene: clutter_006
  frame: 3
  object_id: 1
  name: label_left
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_002
  frame: 6
  object_id: 5
  name: label_front
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 9
  object_id: 1
  name: label_left
  object: can_04
  kind: multi
  verdict: accept
- scene: clutter_000
  frame: 3
  object_id: 1
  name: spine_middle
  object: book_05
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 3
  object_id: 2
  name: label_back
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 9
  object_id: 3
  name: bottom_front_left_corner
  object: book_05
  kind: multi
  verdict: accept
  note: at the cover's bottom-left corner (checked at 16x)
- scene: clutter_000
  frame: 3
  object_id: 1
  name: back_center
  object: book_05
  kind: multi
  verdict: accept
- scene: clutter_002
  frame: 9
  object_id: 5
  name: label_left
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_000
  frame: 3
  object_id: 3
  name: label_left
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 6
  object_id: 3
  name: top_front_left_corner
  object: book_04
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 6
  object_id: 1
  name: label_back
  object: can_02
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 3
  object_id: 3
  name: bottom_front_left_corner
  object: book_05
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 9
  object_id: 4
  name: top_rim_back
  object: can_03
  kind: multi
  verdict: accept
  note: lid seen very obliquely; the rim points cannot be told apart by eye, on the lid
- scene: clutter_007
  frame: 9
  object_id: 4
  name: label_front
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_001
  frame: 6
  object_id: 2
  name: lid_center
  object: can_02
  kind: multi
  verdict: accept
- scene: clutter_006
  frame: 3
  object_id: 5
  name: top_front_right_corner
  object: book_04
  kind: multi
  verdict: accept
- scene: clutter_009
  frame: 0
  object_id: 3
  name: label_front
  object: can_03
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 0
  object_id: 1
  name: bottom_center
  object: can_02
  kind: multi
  verdict: accept
- scene: clutter_009
  frame: 6
  object_id: 1
  name: cover_center
  object: book_03
  kind: multi
  verdict: accept
- scene: clutter_003
  frame: 3
  object_id: 1
  name: spine_middle
  object: book_05
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 6
  object_id: 1
  name: label_left
  object: can_04
  kind: multi
  verdict: accept
- scene: clutter_000
  frame: 6
  object_id: 5
  name: bottom_front_right_corner
  object: book_02
  kind: multi
  verdict: accept
  note: book edge-on; at the foot of the thin front edge
- scene: clutter_005
  frame: 3
  object_id: 2
  name: spine_middle
  object: book_02
  kind: multi
  verdict: accept
- scene: clutter_001
  frame: 6
  object_id: 1
  name: cover_center
  object: book_05
  kind: multi
  verdict: accept
- scene: clutter_000
  frame: 0
  object_id: 2
  name: bottom_center
  object: can_04
  kind: multi
  verdict: accept
- scene: clutter_009
  frame: 6
  object_id: 3
  name: bottom_rim_front
  object: can_03
  kind: multi
  verdict: accept
- scene: clutter_007
  frame: 0
  object_id: 2
  name: label_left
  object: can_03
  kind: multi
  verdict: accept
- scene: clutter_004
  frame: 6
  object_id: 1
  name: cover_center
  object: book_01
  kind: multi
  verdict: accept
- scene: clutter_009
  frame: 0
  object_id: 1
  name: cover_center
  object: book_03
  kind: multi
  verdict: accept
- scene: clutter_002
  frame: 9
  object_id: 5
  name: lid_center
  object: can_01
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 9
  object_id: 1
  name: bottom_rim_front
  object: can_04
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 6
  object_id: 5
  name: label_back
  object: can_02
  kind: multi
  verdict: accept
- scene: clutter_005
  frame: 9
  object_id: 4
  name: back_center
  object: book_04
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 6
  object_id: 2
  name: top_back_left_corner
  object: book_03
  kind: multi
  verdict: accept
- scene: clutter_008
  frame: 3
  object_id: 4
  name: top_rim_back
  object: can_03
  kind: multi
  verdict: accept
- scene: seq_004_can_03
  frame: 14
  object_id: 1
  name: top_rim_front
  object: can_03
  kind: single
  verdict: accept
- scene: seq_011_book_02
  frame: 12
  object_id: 1
  name: back_center
  object: book_02
  kind: single
  verdict: accept
- scene: test_003_book_05
  frame: 23
  object_id: 1
  name: bottom_front_left_corner
  object: book_05
  kind: single
  verdict: accept
- scene: seq_001_book_01
  frame: 3
  object_id: 1
  name: top_front_right_corner
  object: book_01
  kind: single
  verdict: accept
- scene: test_001_book_05
  frame: 17
  object_id: 1
  name: top_front_right_corner
  object: book_05
  kind: single
  verdict: accept
  note: at the cover's top-right corner (checked at 16x)
- scene: test_004_can_05
  frame: 10
  object_id: 1
  name: label_front
  object: can_05
  kind: single
  verdict: accept
- scene: seq_001_book_01
  frame: 6
  object_id: 1
  name: top_front_right_corner
  object: book_01
  kind: single
  verdict: accept
- scene: test_003_book_05
  frame: 15
  object_id: 1
  name: cover_center
  object: book_05
  kind: single
  verdict: accept
- scene: seq_008_can_01
  frame: 17
  object_id: 1
  name: top_rim_back
  object: can_01
  kind: single
  verdict: accept
- scene: test_002_can_05
  frame: 8
  object_id: 1
  name: lid_center
  object: can_05
  kind: single
  verdict: accept
- scene: seq_005_book_03
  frame: 14
  object_id: 1
  name: cover_center
  object: book_03
  kind: single
  verdict: accept
- scene: test_004_can_05
  frame: 23
  object_id: 1
  name: label_front
  object: can_05
  kind: single
  verdict: accept
- scene: seq_001_book_01
  frame: 17
  object_id: 1
  name: top_front_right_corner
  object: book_01
  kind: single
  verdict: accept
  note: about 1.5 px below the navy cover's corner; within 2 px
- scene: seq_010_can_02
  frame: 3
  object_id: 1
  name: label_front
  object: can_02
  kind: single
  verdict: accept
- scene: seq_016_can_01
  frame: 12
  object_id: 1
  name: lid_center
  object: can_01
  kind: single
  verdict: accept
- scene: seq_029_book_03
  frame: 9
  object_id: 1
  name: bottom_back_left_corner
  object: book_03
  kind: single
  verdict: accept
- scene: seq_026_can_02
  frame: 17
  object_id: 1
  name: top_rim_back
  object: can_02
  kind: single
  verdict: accept
- scene: seq_002_can_02
  frame: 12
  object_id: 1
  name: top_rim_front
  object: can_02
  kind: single
  verdict: accept
- scene: test_007_book_05
  frame: 4
  object_id: 1
  name: cover_center
  object: book_05
  kind: single
  verdict: accept
  note: 'face centre: the print (triangle) puts it a few px nearer the triangle''s base, not certain enough
    to move'
- scene: seq_003_book_02
  frame: 3
  object_id: 1
  name: bottom_front_left_corner
  object: book_02
  kind: single
  verdict: accept
- scene: seq_028_can_03
  frame: 23
  object_id: 1
  name: label_left
  object: can_03
  kind: single
  verdict: accept
- scene: seq_022_can_04
  frame: 23
  object_id: 1
  name: top_rim_front
  object: can_04
  kind: single
  verdict: accept
- scene: test_003_book_05
  frame: 19
  object_id: 1
  name: bottom_front_left_corner
  object: book_05
  kind: single
  verdict: accept
- scene: test_005_book_05
  frame: 15
  object_id: 1
  name: top_front_right_corner
  object: book_05
  kind: single
  verdict: accept
- scene: seq_005_book_03
  frame: 0
  object_id: 1
  name: spine_middle
  object: book_03
  kind: single
  verdict: accept
- scene: seq_016_can_01
  frame: 3
  object_id: 1
  name: lid_center
  object: can_01
  kind: single
  verdict: accept
- scene: seq_023_book_04
  frame: 0
  object_id: 1
  name: bottom_front_left_corner
  object: book_04
  kind: single
  verdict: accept
- scene: seq_007_book_04
  frame: 6
  object_id: 1
  name: cover_center
  object: book_04
  kind: single
  verdict: accept
- scene: seq_006_can_04
  frame: 17
  object_id: 1
  name: label_front
  object: can_04
  kind: single
  verdict: accept
- scene: test_007_book_05
  frame: 6
  object_id: 1
  name: spine_middle
  object: book_05
  kind: single
  verdict: accept
- scene: seq_008_can_01
  frame: 14
  object_id: 1
  name: top_rim_back
  object: can_01
  kind: single
  verdict: accept
- scene: seq_017_book_01
  frame: 6
  object_id: 1
  name: fore_edge_middle
  object: book_01
  kind: single
  verdict: accept
- scene: seq_000_can_01
  frame: 23
  object_id: 1
  name: lid_center
  object: can_01
  kind: single
  verdict: accept
- scene: seq_028_can_03
  frame: 9
  object_id: 1
  name: bottom_rim_front
  object: can_03
  kind: single
  verdict: accept
  note: end of a lying can; which end is the bottom cannot be seen, on the end's rim
- scene: seq_003_book_02
  frame: 6
  object_id: 1
  name: fore_edge_middle
  object: book_02
  kind: single
  verdict: accept
- scene: seq_008_can_01
  frame: 3
  object_id: 1
  name: label_back
  object: can_01
  kind: single
  verdict: accept
- scene: seq_003_book_02
  frame: 9
  object_id: 1
  name: cover_center
  object: book_02
  kind: single
  verdict: accept
- scene: seq_028_can_03
  frame: 6
  object_id: 1
  name: label_left
  object: can_03
  kind: single
  verdict: accept
- scene: seq_010_can_02
  frame: 17
  object_id: 1
  name: top_rim_front
  object: can_02
  kind: single
  verdict: accept
- scene: seq_018_can_02
  frame: 6
  object_id: 1
  name: label_left
  object: can_02
  kind: single
  verdict: accept
- scene: seq_017_book_01
  frame: 0
  object_id: 1
  name: fore_edge_middle
  object: book_01
  kind: single
  verdict: accept
  note: on an edge's middle; which edge (fore-edge or tail) the back's print fixes is not certain at this
    size
- scene: seq_012_can_03
  frame: 12
  object_id: 1
  name: top_rim_back
  object: can_03
  kind: single
  verdict: accept
- scene: seq_001_book_01
  frame: 0
  object_id: 1
  name: fore_edge_middle
  object: book_01
  kind: single
  verdict: accept
- scene: seq_017_book_01
  frame: 0
  object_id: 1
  name: back_center
  object: book_01
  kind: single
  verdict: accept
- scene: test_006_can_05
  frame: 10
  object_id: 1
  name: label_back
  object: can_05
  kind: single
  verdict: accept
- scene: seq_017_book_01
  frame: 9
  object_id: 1
  name: top_front_right_corner
  object: book_01
  kind: single
  verdict: accept
- scene: seq_008_can_01
  frame: 6
  object_id: 1
  name: lid_center
  object: can_01
  kind: single
  verdict: accept
- scene: seq_007_book_04
  frame: 9
  object_id: 1
  name: top_front_right_corner
  object: book_04
  kind: single
  verdict: accept
- scene: seq_010_can_02
  frame: 6
  object_id: 1
  name: top_rim_front
  object: can_02
  kind: single
  verdict: accept
- scene: seq_019_book_02
  frame: 9
  object_id: 1
  name: back_center
  object: book_02
  kind: single
  verdict: accept
