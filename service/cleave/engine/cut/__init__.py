"""The cut: the mesh split among the broken cells (locate, clip, caps), fast and reference paths."""
