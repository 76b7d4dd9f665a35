"""Figures of flown episodes and training runs: matplotlib plots, videos and the HTML replay (the
3-D scene they draw with is agilequad.scene)."""
