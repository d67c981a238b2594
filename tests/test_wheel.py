"""hexlib as a plain wheel (as on a Dask worker): the parameter files come with it."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_wheel_works_outside_the_checkout(tmp_path):
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels),
                    str(ROOT)], check=True, cwd=tmp_path)
    whl = next(wheels.glob("hexlib-*.whl"))
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(whl)],
                   check=True, cwd=tmp_path)
    code = ("import hexlib, hexlib.sensing, hexlib.paper, pathlib; r = hexlib.nominal_robot(); "
            "v = hexlib.walking_speed([r], 800.0, 0.5, transient_s=0.02, window_s=0.02)[0]; "
            "print(pathlib.Path(hexlib.__file__).resolve().parent, hexlib.__version__, v, "
            "hexlib.sensing.chosen_feature().channel_name, hexlib.paper.value('fig10.pso_mean_mm_s'))")
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
                         env={"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert out.returncode == 0, out.stderr[-2000:]
    where, version, speed, feature, pso = out.stdout.split()
    assert (feature, pso) == ("z_L3_340", "3.55")  # the shipped feature and paper numbers come with the wheel
    assert Path(where) == (site / "hexlib").resolve()  # the wheel, not the checkout
    assert version != "0+unknown"
    assert float(speed) == float(speed)  # finite number, not NaN


def test_wheel_finds_its_data_by_the_one_rule(tmp_path):
    """Outside the checkout a wheel has no atlases: the message names the rule and HEXLIB_DATA_DIR; after
    `python -m hexlib.data extract` of the checkout's data archive (make dist) into HEXLIB_DATA_DIR, a
    tabulated swarm runs, bit-identical to the checkout's, and nothing was written into the package."""
    wheels = tmp_path / "wheels"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheels),
                    str(ROOT)], check=True, cwd=tmp_path)
    site = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site),
                    str(next(wheels.glob("hexlib-*.whl")))], check=True, cwd=tmp_path)
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_dist.py"), "--out", str(tmp_path / "dist")], check=True)
    archive = next((tmp_path / "dist").glob("hexlib-data-*.tar.gz"))
    code = ("import numpy as np; from hexlib.atlas import load_atlas, AtlasObjective; a = load_atlas('d1.0'); "
            "o = AtlasObjective(a, a.draw_swarm(20, np.random.default_rng(1))); "
            "print(repr(float(o.evaluate(np.full(20, 333.0), np.full(20, 0.42)).speed_mm_s.sum())))")
    env = {"PYTHONPATH": str(site), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "HEXLIB_DATA_DIR": str(tmp_path / "hexdata")}
    missing = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert missing.returncode != 0 and "HEXLIB_DATA_DIR" in missing.stderr and "hexlib.data extract" in missing.stderr
    ex = subprocess.run([sys.executable, "-m", "hexlib.data", "extract", str(archive)], cwd=tmp_path, capture_output=True,
                        text=True, env=env)
    assert ex.returncode == 0, ex.stderr
    out = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    here = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert out.stdout == here.stdout  # the same table, read from the data directory
    assert not list((site / "hexlib").rglob("*.npz"))  # nothing written into the installed package
    where = subprocess.run([sys.executable, "-m", "hexlib.data", "where"], cwd=tmp_path, capture_output=True,
                           text=True, env=env).stdout
    assert str(tmp_path / "hexdata") in where
