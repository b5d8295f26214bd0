"""Output: the GLB writer, its materials and standard glTF physics."""
