"""Islands: connected pieces per cell, the remainder, tiny pieces merged."""
