"""TSDF reconstruction of scenes."""
