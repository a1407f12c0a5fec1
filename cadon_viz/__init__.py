"""cadon-viz: self-supervised, class-aware dense object descriptors and a browser tool."""

__version__ = "0.1.0"
