"""``underact identify``: a robot's parameters from its recordings."""
