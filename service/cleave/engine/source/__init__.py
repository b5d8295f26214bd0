"""What a fracture cuts: the source surface, its inputs, point-in-mesh queries."""
