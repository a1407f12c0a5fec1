"""The browser app (``cadon-viz serve``): shared state, one module per panel, the caches
behind a click, and the Rerun export (docs/app.md).
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "App": "app",
    "AppContext": "context",
})
