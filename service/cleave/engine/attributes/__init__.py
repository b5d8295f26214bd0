"""Render attributes of cut pieces: exterior attributes from the source, interior UVs."""
