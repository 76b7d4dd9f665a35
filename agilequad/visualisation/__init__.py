"""Visualisation: matplotlib figures, the pybullet scene, videos and the demo."""
