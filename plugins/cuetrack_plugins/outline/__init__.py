"""The head-outline cue plugin (Birchfield-style gradient along the projected head ellipse)."""
