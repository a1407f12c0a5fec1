"""State the labelling panels of every browser share: the dataset, the schema, the one
:class:`LabelStore`, and a watcher that tells every panel when the journal grew (an edit by
another browser tab, or by another process such as ``cadon-label import``)."""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from cadon_viz.data.scene import Dataset
from cadon_viz.label.frame import ImageKey
from cadon_viz.label.progress import ImageProgress, offered_scenes, progress
from cadon_viz.label.schema import Schema
from cadon_viz.label.store import LabelStore

Kinds = Literal["all", "multi_object", "single_object"]


@dataclass(frozen=True)
class Saved:
    """The event a panel shows once an edit is durable: ``Saved #serial: text``."""

    serial: int
    text: str


@dataclass(eq=False)
class LabelContext:
    """Shared labelling state.

    Attributes:
        dataset: The dataset being labelled.
        schema: Keypoint names per category.
        store: The journal every client writes through.
        annotator: Default name recorded with each label.
        kinds: Which scenes are offered: multi-object first, then single-object.
    """

    dataset: Dataset
    schema: Schema
    store: LabelStore
    annotator: str = "unknown"
    kinds: Kinds = "all"
    _serial: int = 0
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _stop: threading.Event = field(default_factory=threading.Event)

    def kind_list(self) -> list[str]:
        return ["multi_object", "single_object"] if self.kinds == "all" else [self.kinds]

    def images(self) -> list[ImageKey]:
        """Every frame offered for labelling, in order."""
        return [(s.name, i) for kind in self.kind_list()
                for s in offered_scenes(self.dataset, kind) for i in s.indices]

    def progress(self) -> list[ImageProgress]:
        """Labelled / expected keypoints of every offered image (see ``label.progress``)."""
        rows: list[ImageProgress] = []
        for kind in self.kind_list():
            rows += progress(self.store, self.dataset, self.schema, kind)
        return rows

    def saved(self, text: str) -> Saved:
        """A numbered "saved" event; call only after the store's write has returned."""
        with self._lock:
            self._serial += 1
            return Saved(self._serial, text)

    def watch(self, panels: Callable[[], Iterable], every: float = 0.4) -> threading.Thread:
        """Starts a daemon thread calling ``refresh()`` on every panel ``panels()`` yields
        whenever the journal's size changes."""
        def loop() -> None:
            last = -1
            while not self._stop.wait(every):
                size = _size(self.store.path)
                if size == last:
                    continue
                last = size
                for panel in list(panels()):
                    try:
                        panel.refresh()
                    except Exception as e:  # noqa: BLE001 - a closing tab must not stop others
                        print(f"WARNING label refresh failed: {e}")

        thread = threading.Thread(target=loop, name="label-watch", daemon=True)
        thread.start()
        return thread

    def stop(self) -> None:
        self._stop.set()


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except FileNotFoundError:
        return 0
