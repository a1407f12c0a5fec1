"""One module per panel; each owns a GUI folder and a scene-tree root for one client.

The base class is :class:`cadon_viz.viz.panels.base.Panel`; the table of panels the app
builds for each client is :data:`cadon_viz.viz.app.PANELS`.
"""
