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
