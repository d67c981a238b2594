"""Notebook 14: a simulated lab day through the bench command line (:mod:`hexlib.lab`)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np
import pandas as pd

from .._validation import check_generator, check_real
from ..lab import Lab, main
from ..optimize.objective import RobotSwarmObjective, SwarmObjective


class BenchCamera(SwarmObjective):
    """Simulated robots seen by an overhead camera: the simulated speed plus Gaussian tracking noise of
    ``noise_sd_mm_s``, drawn from the camera's own generator (so the optimiser's stream is untouched and
    a day through the command line can be compared with ``run()`` on the same camera)."""

    def __init__(self, robots, noise_sd_mm_s: float, rng: np.random.Generator, feature=None):
        from ..sensing import chosen_feature

        super().__init__(noise_mm_s=0.0)
        feature = chosen_feature() if feature is None else feature
        check_generator(rng)
        self.noise_sd_mm_s = check_real(noise_sd_mm_s, "noise_sd_mm_s", low=0.0)
        self._sim = RobotSwarmObjective(robots, feature=feature)
        self._rng = rng

    @property
    def n_robots(self) -> int:
        return self._sim.n_robots

    @property
    def has_feature(self) -> bool:
        return True

    def _speed(self, frequency_hz, duty_cycle, need_feature):
        ev = self._sim.evaluate(frequency_hz, duty_cycle, need_feature=need_feature)
        return ev.speed_mm_s + self._rng.normal(0.0, self.noise_sd_mm_s, ev.speed_mm_s.size), ev.feature


def _measure(camera: BenchCamera, asked: pd.DataFrame, ids, lost=()):
    """The bench's measurements of the asked robots (a lost robot is not measured: NaN)."""
    idx = [ids.index(r) for r in asked["robot"]]
    x = np.tile([500.0, 0.5], (camera.n_robots, 1))  # robots not asked are not driven: placeholder setting
    x[idx] = asked[["frequency_hz", "duty_cycle"]].to_numpy()
    ev = camera.evaluate(x[:, 0], x[:, 1], need_feature=True)
    out = pd.DataFrame({"robot": asked["robot"].to_numpy(), "speed_mm_s": ev.speed_mm_s[idx], "feature": ev.feature[idx]})
    out.loc[out["robot"].isin(list(lost)), ["speed_mm_s", "feature"]] = np.nan
    return out


def lab_day(workdir, camera: BenchCamera, *, algorithm: str, n_iterations: int, seed: int, lose: str | None = None,
            lose_at: int | None = None, interrupt_at: int | None = None) -> dict:
    """Run a whole day through ``python -m hexlib.lab`` (its ``main``): ``new``, then per iteration
    ``ask --out settings.csv``, the camera's measurements written to CSV, ``tell`` in two batches
    (morning and afternoon robots). Robot ``lose`` falls off the bench at iteration ``lose_at``: it is
    not measured in that iteration (NaN) and ``retire``\\ d after it. At ``interrupt_at`` the day stops
    after the first batch and resumes from the state file alone (a new :class:`Lab` object). Returns
    the lab, the commands run and their exit codes."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    state = workdir / "day.lab"
    if state.exists():
        state.unlink()
    commands = []

    def cli(*args):
        out = io.StringIO()
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            rc = main([str(a) for a in args])
        said = out.getvalue().strip().replace(str(workdir) + "/", "")
        commands.append({"command": "python -m hexlib.lab " + " ".join(str(a) for a in args).replace(str(workdir) + "/", ""),
                         "exit": rc, "says": said.splitlines()[0] if said else ""})
        if rc != 0:
            raise RuntimeError(f"hexlib.lab {args[0]} failed (exit {rc}); see the message above")

    n = camera.n_robots
    cli("new", "--algorithm", algorithm, "--robots", n, "--iterations", n_iterations, "--seed", seed, "--state", state)
    ids = [f"R{i + 1:02d}" for i in range(n)]
    retired = []
    for k in range(n_iterations):
        cli("ask", "--state", state, "--out", workdir / "settings.csv")
        asked = pd.read_csv(workdir / "settings.csv")
        lost = [lose] if lose is not None and k == lose_at else []
        measured = _measure(camera, asked, ids, lost)
        half = len(measured) // 2
        for part, rows in (("am", measured.iloc[:half]), ("pm", measured.iloc[half:])):
            rows.to_csv(workdir / f"measured_{k}_{part}.csv", index=False)
            cli("tell", "--state", state, workdir / f"measured_{k}_{part}.csv")
            if k == interrupt_at and part == "am":
                commands.append({"command": "(interrupted: the session ends; the next command starts from day.lab)",
                                 "exit": 0, "says": ""})
                cli("status", "--state", state)
        if lose is not None and k == lose_at:
            cli("retire", "--state", state, lose)
            retired.append(lose)
    cli("deploy", "--state", state, "--out", workdir / "deploy.csv")
    return {"lab": Lab.load(state), "commands": pd.DataFrame(commands), "retired": retired}


def deployed_vs_oracle(deploy: pd.DataFrame, robots, oracle_speed_mm_s) -> pd.DataFrame:
    """Each robot's deployed setting with its simulated speed there, against its oracle (best grid speed)."""
    from ..model.sim import walking_speed

    f = deploy["frequency_hz"].to_numpy()
    d = deploy["duty_cycle"].to_numpy()
    v = walking_speed(list(robots), f, d)
    out = deploy.copy()
    out["deployed_speed_mm_s"] = v
    out["oracle_speed_mm_s"] = np.asarray(oracle_speed_mm_s, float)
    out["frac_oracle"] = v / out["oracle_speed_mm_s"]
    return out


def grid_oracle(robots, freqs_hz, duties) -> np.ndarray:
    """Each robot's best simulated speed over a (frequency x duty-cycle) grid (its oracle on the grid)."""
    from ..landscape import best_per_robot, speed_landscape

    grid = speed_landscape(list(robots), freqs_hz, duties, details=())
    return best_per_robot(grid)["speed_mm_s"].to_numpy()


def day_curve(result) -> pd.DataFrame:
    """Swarm mean of the measured speed and of the best so far per iteration (missing trials left out)."""
    h = result.history
    return h.groupby("iteration").agg(measured_mm_s=("speed_mm_s", "mean"), best_so_far_mm_s=("best_speed_mm_s", "mean"),
                                      measured_robots=("speed_mm_s", "count")).reset_index()


def trials_needed(swarm_size_table: pd.DataFrame, n_robots: int) -> pd.DataFrame:
    """What the size study (notebook 13) predicts for a swarm of ``n_robots`` (the nearest size it
    ran): the settling iteration (median and 95 % CI of the mean over swarms) and the trials a day of
    ``n_robots`` robots would need to get there."""
    sizes = np.array(sorted(swarm_size_table["n_robots"].unique()))
    if sizes.size == 0:
        raise ValueError("the swarm-size table is empty")
    nearest = int(sizes[np.argmin(np.abs(sizes - n_robots))])
    t = swarm_size_table[swarm_size_table["n_robots"] == nearest].copy()
    t["bench_robots"] = n_robots
    t["trials_median"] = (t["settling_median"] + 1) * n_robots
    t["trials_hi"] = (np.ceil(t["settling_hi"]) + 1) * n_robots
    return t[["algorithm", "n_robots", "bench_robots", "n_seeds", "settling_median", "settling_mean", "settling_lo", "settling_hi",
              "final_mm_s", "trials_median", "trials_hi"]]


def same_run(a, b) -> pd.DataFrame:
    """Is result ``a`` the same run as ``b``, bit for bit? One row per part compared."""
    rows = [("history (every trial, best so far, group)", a.history.equals(b.history)),
            ("best settings", np.array_equal(a.best_params_, b.best_params_)),
            ("best speeds", np.array_equal(a.best_speed_mm_s_, b.best_speed_mm_s_, equal_nan=True)),
            ("final groups", np.array_equal(a.groups_, b.groups_) if a.groups_ is not None else b.groups_ is None)]
    return pd.DataFrame(rows, columns=["compared", "identical"])


def plot_day(curve: pd.DataFrame, lost_at: int | None, n_robots: int):
    """The day's swarm mean per iteration: measured and best so far (camera speeds)."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    ax.plot(curve["iteration"], curve["measured_mm_s"], "o-", label="measured this iteration")
    ax.plot(curve["iteration"], curve["best_so_far_mm_s"], "s-", label="best so far (per robot)")
    if lost_at is not None:
        ax.axvline(lost_at, color="0.5", ls=":", lw=1)
        ax.annotate("a robot falls off: not measured, then retired", (lost_at, ax.get_ylim()[0]), xytext=(4, 6),
                    textcoords="offset points", fontsize=8, color="0.3")
    ax.set_xlabel("iteration (one trial per robot)")
    ax.set_ylabel("swarm mean speed (mm/s)")
    ax.set_title(f"A simulated lab day: {n_robots} robots through python -m hexlib.lab", fontsize=10)
    ax.legend(frameon=False, fontsize=8)
    fig.tight_layout()
    return fig
