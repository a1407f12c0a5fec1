"""The labelling tool (``cadon-label``): sessions, the durable label journal, the panel and
its review, schemas, export and import (docs/labelling.md).
"""

from cadon_viz.registry import lazy_exports

__all__, __getattr__, __dir__ = lazy_exports(__name__, {
    "export_keypoints": "export",
    "load_schema": "schema",
    "Session": "session",
    "read_session": "session",
    "JournalError": "store",
    "Label": "store",
    "LabelStore": "store",
})
