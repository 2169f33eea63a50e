"""EffiNav: training-free VLM object-goal navigation. The library never imports rerun or app."""

__version__ = "0.1.0"
