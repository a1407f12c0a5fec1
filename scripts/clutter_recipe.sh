# The clutter recipe of docs/results/clutter.md, sourced by the protocol scripts and
# scripts/ship_demo.sh: half of the pairs are synthetic multi-object pairs (one or two objects of
# other training sequences pasted over both images, cadon_viz/train/clutter.py) and a
# background margin of 2.0, as Dense Object Nets' multi-object configurations.
# shellcheck disable=SC2034  # read by the scripts that source this file
CLUTTER_RECIPE="--clutter.synthetic 0.5 --clutter.objects 2 --clutter.into both \
--clutter.background-margin 2.0"
