"""Physics of fragments: mass properties, initial velocities, the bond graph."""
