"""The pattern placed in the mesh frame: alignment to the impact, aligned cells."""
