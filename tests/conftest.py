import os

import numpy as np
import pytest

# Headless matplotlib for the test suite; must run before anything imports matplotlib.
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def syn_pool(tmp_path, monkeypatch):
    """Three synthetic atlases in a temporary atlas directory: "syn" (40 robots, diversity 1), "syn0"
    (the one robot of diversity 0) and "syn2" (30 robots, diversity 2); returns "syn"."""
    import hexlib.atlas as A

    for name, n, seed, diversity in (("syn", 40, 0, 1.0), ("syn0", 1, 0, 0.0), ("syn2", 30, 1, 2.0)):
        A.save_atlas(A.synthetic_atlas(n, np.random.default_rng(seed), pool=name, diversity=diversity),
                     tmp_path / f"{name}.npz")
    monkeypatch.setattr(A, "ATLAS_DIR", tmp_path)
    return "syn"
