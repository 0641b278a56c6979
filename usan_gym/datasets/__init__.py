"""Datasets generated from the simulator: robot-camera images of the visual contexts, formation tracks."""
