"""Visualisation: matplotlib figures and videos of flown episodes (the scene is in agilequad.rendering)."""
