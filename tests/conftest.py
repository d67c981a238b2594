import os

# Headless matplotlib for the test suite; must run before anything imports matplotlib.
os.environ.setdefault("MPLBACKEND", "Agg")
