"""The BOP dataset format (Hodaň et al., bop_toolkit): import into and export from the
Dense Object Nets layout.

- :mod:`cadon_viz.bop.format`: paths, parsing and validation of BOP's JSON, PNG and PLY
  files (every error a :class:`cadon_viz.data.DatasetError` naming the file).
- :mod:`cadon_viz.bop.convert`: pure conversions (camera poses from object poses, instance
  masks, depth units, farthest-point keypoints and their projection).
- :mod:`cadon_viz.bop.importer` / :mod:`cadon_viz.bop.exporter`: the two directions.
- :mod:`cadon_viz.bop.commands`: ``cadon-viz import-bop`` and ``cadon-viz export-bop``.
"""
