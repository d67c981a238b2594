"""Tuning a real swarm on the bench: a lab state that survives the day, and its command line.

A :class:`Lab` is an ask/tell run (:mod:`hexlib.optimize.session`) whose every measurement is saved,
atomically, to a JSON state file after each ``tell`` or ``retire``. The file holds the optimiser and its
parameters, the seed of its generator, the robots, the bounds and every event in order; loading it
replays the events from the seed, so a resumed run is exactly the run that was interrupted (the replay
also checks every asked setting against the one stored, bit for bit). A state written by another schema
or hexlib version, or whose replay does not give the stored settings, is refused by name.

Command line (``python -m hexlib.lab``)::

    new     --algorithm cpso --robots 20 --iterations 10 --seed 1 --state day1.lab
    ask     --state day1.lab [--out settings.csv]      # the settings to apply now
    tell    --state day1.lab measured.csv              # robot, speed_mm_s[, feature]; empty = not measured
    retire  --state day1.lab R07                       # a robot leaves the run
    status  --state day1.lab                           # iteration, what to run now, best per robot
    deploy  --state day1.lab [--out deploy.csv]        # the final setting of every robot

Measured speeds are in mm/s; a ``speed_mm_s`` column whose values all look like m/s (below 0.05 in
magnitude) is warned about. Missing and retired robots follow the rule of :mod:`hexlib.optimize.session`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["Lab", "LabStateError", "main", "LAB_SCHEMA"]

LAB_SCHEMA = "hexlib-lab/1"
#: |speed| below this in every row of a speed_mm_s column looks like m/s (robots walk 0.1-30 mm/s)
MS_SIZED = 0.05


class LabStateError(ValueError):
    """A lab state file that cannot be used: names the file, the reason and what to do."""


def _version() -> str:
    from . import __version__

    return __version__


def _json_value(name, v):
    if isinstance(v, (bool, int, float, str)) or v is None:
        return v
    if isinstance(v, (list, tuple)) and all(isinstance(e, (bool, int, float, str)) for e in v):
        return list(v)
    raise ValueError(f"parameter {name}={v!r} cannot be stored in a lab state: give numbers, strings or lists")


class Lab:
    """An ask/tell run saved after every measurement (see the module docstring)."""

    def __init__(self, path, record, session):
        self.path = Path(path)
        self.record = record
        self.session = session

    # ------------------------------------------------------------------ creation and loading
    @classmethod
    def new(cls, path, algorithm: str, n_robots: int, n_iterations: int, seed: int, *, robot_ids=None,
            overwrite: bool = False, **params) -> Lab:
        """Open a new run of ``algorithm`` (a name of :data:`hexlib.cells.OPTIMIZERS`) over ``n_robots``
        robots and save its state at ``path``; ``params`` are the optimiser's own parameters."""
        from ._validation import check_int

        path = Path(path)
        if path.exists() and not overwrite:
            raise LabStateError(f"{path} exists: load it to resume (Lab.load / the other commands), or choose another file")
        n_robots = check_int(n_robots, "n_robots", low=1)
        seed = check_int(seed, "seed", low=0)
        ids = [f"R{i + 1:02d}" for i in range(n_robots)] if robot_ids is None else [str(r) for r in robot_ids]
        record = {"schema": LAB_SCHEMA, "hexlib_version": _version(), "algorithm": algorithm,
                  "params": {k: _json_value(k, v) for k, v in params.items()}, "n_robots": n_robots,
                  "robot_ids": ids, "n_iterations": check_int(n_iterations, "n_iterations", low=1), "seed": seed,
                  "created": datetime.now(UTC).isoformat(timespec="seconds"), "events": []}
        lab = cls(path, record, cls._open(record))
        record["bounds"] = {"lower": lab.session.optimizer.space.lower.tolist(),
                            "upper": lab.session.optimizer.space.upper.tolist()}
        lab.save()
        return lab

    @staticmethod
    def _open(record):
        from .cells import make_optimizer

        opt = make_optimizer(record["algorithm"], **record["params"])
        return opt.start(record["n_robots"], record["n_iterations"], rng=np.random.default_rng(record["seed"]),
                         robot_ids=record["robot_ids"])

    @classmethod
    def load(cls, path) -> Lab:
        """Resume the run saved at ``path`` (replays its events from the seed)."""
        path = Path(path)
        try:
            record = json.loads(path.read_text())
        except FileNotFoundError:
            raise LabStateError(f"{path} does not exist: start a run with `python -m hexlib.lab new ... --state {path}`") from None
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
            raise LabStateError(f"{path} is not a readable lab state ({type(e).__name__}: {e}); restore it from a "
                                "backup or start a new run") from None
        if not isinstance(record, dict) or record.get("schema") != LAB_SCHEMA:
            got = record.get("schema") if isinstance(record, dict) else type(record).__name__
            raise LabStateError(f"{path} has schema {got!r}, this hexlib reads {LAB_SCHEMA!r}: it was written by another "
                                "program or version")
        if record.get("hexlib_version") != _version():
            raise LabStateError(f"{path} was written by hexlib {record.get('hexlib_version')!r}, this is {_version()!r}: "
                                "resume it with that version (another version may propose other settings)")
        lab = cls(path, record, cls._open(record))
        space = lab.session.optimizer.space
        bounds = {"lower": space.lower.tolist(), "upper": space.upper.tolist()}
        if record.get("bounds") != bounds:
            raise LabStateError(f"{path} was written for the bounds {record.get('bounds')}, this optimiser has {bounds}: "
                                "the state cannot be resumed with other bounds")
        for j, ev in enumerate(record["events"]):
            lab._apply(ev, check=f"{path}, event {j}")
        return lab

    def save(self) -> Path:
        """Write the state atomically (a temporary file renamed over the old one)."""
        self.record["saved"] = datetime.now(UTC).isoformat(timespec="seconds")
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps(self.record, indent=1) + "\n")
        os.replace(tmp, self.path)
        return self.path

    # ------------------------------------------------------------------ the day's work
    def ask(self) -> pd.DataFrame:
        return self.session.ask()

    def tell(self, measured: pd.DataFrame) -> None:
        """Measurements of some or all pending robots: a table with ``robot``, ``speed_mm_s`` (NaN = not
        measured) and, on iterations that need it, ``feature``. Saved before returning."""
        measured = _check_measurements(measured, self.session)
        robots = measured["robot"].tolist()
        x = self.session.positions()
        idx = [self.session.robot_ids.index(r) for r in robots]
        ev = {"kind": "tell", "iteration": self.session.iteration, "robots": robots,
              "speed_mm_s": [None if not np.isfinite(v) else float(v) for v in measured["speed_mm_s"]],
              "feature": None if "feature" not in measured else
              [None if not np.isfinite(v) else float(v) for v in measured["feature"]],
              "asked": x[idx].tolist()}
        self._apply(ev)
        self.record["events"].append(ev)
        self.save()

    def retire(self, robot) -> None:
        ev = {"kind": "retire", "iteration": self.session.iteration, "robot": str(robot)}
        self._apply(ev)
        self.record["events"].append(ev)
        self.save()

    def _apply(self, ev, check=None):
        s = self.session
        if ev["kind"] == "retire":
            s.retire(ev["robot"])
            return
        x = s.positions()
        if check is not None:
            idx = [s.robot_ids.index(r) for r in ev["robots"]]
            if not np.array_equal(x[idx], np.asarray(ev["asked"], float)):
                raise LabStateError(f"{check}: replaying the run does not give the settings that were asked (another "
                                    "optimiser version or an edited file); the state cannot be resumed")
        speed = np.array([np.nan if v is None else v for v in ev["speed_mm_s"]], float)
        feat = None if ev["feature"] is None else np.array([np.nan if v is None else v for v in ev["feature"]], float)
        s.tell(speed, feature=feat, robots=ev["robots"])

    # ------------------------------------------------------------------ reading the run
    def status(self) -> dict:
        s = self.session
        best = None
        if s.iteration > 0:
            res = s.result()
            best = pd.DataFrame({"robot": list(s.robot_ids), "best_speed_mm_s": res.best_speed_mm_s_,
                                 "frequency_hz": res.best_params_[:, 0], "duty_cycle": res.best_params_[:, 1],
                                 "retired": s.retired})
        return {"algorithm": self.record["algorithm"], "iteration": s.iteration, "n_iterations": s.n_iterations,
                "done": s.done, "pending": [] if s.done else s.pending,
                "retired": [r for r, x in zip(s.robot_ids, s.retired) if x], "best": best}

    def deploy(self) -> pd.DataFrame:
        """The setting to leave each robot at: its best measured setting so far (NaN speed: never measured)."""
        s = self.session
        if s.iteration == 0:
            raise LabStateError(f"{self.path}: no iteration is complete yet, so no robot has a best setting to deploy")
        res = s.result()
        h = res.history
        trials = h.dropna(subset=["speed_mm_s"]).groupby("robot").size().reindex(range(s.n_robots), fill_value=0)
        return pd.DataFrame({"robot": list(s.robot_ids), "frequency_hz": res.best_params_[:, 0],
                             "duty_cycle": res.best_params_[:, 1], "best_speed_mm_s": res.best_speed_mm_s_,
                             "measured_trials": trials.to_numpy(), "retired": s.retired})


def _check_measurements(measured, session) -> pd.DataFrame:
    if not isinstance(measured, pd.DataFrame):
        raise ValueError(f"measurements must be a table (pandas DataFrame), got {type(measured).__name__}")
    missing = [c for c in ("robot", "speed_mm_s") if c not in measured.columns]
    if missing:
        raise ValueError(f"the measurements lack column(s) {missing}; columns are robot, speed_mm_s[, feature] "
                         f"(got {list(measured.columns)})")
    m = measured.copy()
    m["robot"] = m["robot"].astype(str).str.strip()
    dup = sorted(m.loc[m["robot"].duplicated(), "robot"].unique())
    if dup:
        raise ValueError(f"robots {dup} appear more than once in the measurements: one row per robot and iteration")
    unknown = sorted(set(m["robot"]) - set(session.robot_ids))
    if unknown:
        raise ValueError(f"robots {unknown} are not in this run (its robots: {list(session.robot_ids)}): "
                         "measurements of another swarm?")
    try:
        m["speed_mm_s"] = pd.to_numeric(m["speed_mm_s"])
    except (TypeError, ValueError):
        raise ValueError("speed_mm_s holds non-numbers: give mm/s, or leave a cell empty for a robot not measured") from None
    v = m["speed_mm_s"].to_numpy(float)
    fin = v[np.isfinite(v)]
    if fin.size and np.all(np.abs(fin) < MS_SIZED) and np.any(fin != 0):
        warnings.warn(f"every speed_mm_s value is below {MS_SIZED} in magnitude (max {np.abs(fin).max():.3g}): "
                      "were the speeds given in m/s? robots walk 0.1-30 mm/s", UserWarning, stacklevel=3)
    if "feature" in m:
        m["feature"] = pd.to_numeric(m["feature"])
    return m


# ------------------------------------------------------------------------------------------ CLI
#: measured values and settings read back exactly as written: pandas >= 3 parses floats round-trip by
#: default (and deprecates the option); pandas 2 needs it
_EXACT_FLOATS = {} if int(pd.__version__.split(".")[0]) >= 3 else {"float_precision": "round_trip"}


def _read_csv(path) -> pd.DataFrame:
    try:
        return pd.read_csv(path, **_EXACT_FLOATS)
    except FileNotFoundError:
        raise ValueError(f"{path} does not exist: give the CSV of measurements (robot, speed_mm_s[, feature])") from None
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as e:
        raise ValueError(f"{path} is not a readable CSV ({type(e).__name__}): columns robot, speed_mm_s[, feature]") from None


def _params(pairs):
    out = {}
    for p in pairs or []:
        if "=" not in p:
            raise ValueError(f"--param {p!r}: write name=value")
        k, v = p.split("=", 1)
        try:
            out[k] = json.loads(v)
        except json.JSONDecodeError:
            out[k] = v
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hexlib.lab", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    n = sub.add_parser("new", help="start a run")
    n.add_argument("--algorithm", required=True)
    n.add_argument("--robots", type=int, required=True, help="number of robots (ids R01, R02, ...)")
    n.add_argument("--robot-ids", default=None, help="comma-separated ids instead")
    n.add_argument("--iterations", type=int, default=10)
    n.add_argument("--seed", type=int, default=0)
    n.add_argument("--param", action="append", help="an optimiser parameter, name=value (repeatable)")
    for name in ("new", "ask", "tell", "retire", "status", "deploy"):
        p = n if name == "new" else sub.add_parser(name)
        p.add_argument("--state", required=True, help="the lab state file")
        if name in ("ask", "deploy"):
            p.add_argument("--out", default=None, help="write the table to this CSV (default: print it)")
    sub.choices["tell"].add_argument("csv", help="measurements: robot, speed_mm_s[, feature]")
    sub.choices["retire"].add_argument("robot")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "new":
            ids = None if args.robot_ids is None else args.robot_ids.split(",")
            lab = Lab.new(args.state, args.algorithm, args.robots if ids is None else len(ids), args.iterations,
                          args.seed, robot_ids=ids, **_params(args.param))
            print(f"new {args.algorithm} run over {lab.session.n_robots} robots, {args.iterations} iterations: {args.state}")
            return 0
        lab = Lab.load(args.state)
        if args.cmd == "ask" or args.cmd == "deploy":
            table = lab.ask() if args.cmd == "ask" else lab.deploy()
            if args.out:
                table.to_csv(args.out, index=False)
                print(f"wrote {args.out} ({len(table)} robots)")
            else:
                print(table.to_string(index=False))
        elif args.cmd == "tell":
            it = lab.session.iteration
            lab.tell(_read_csv(args.csv))
            st = lab.status()
            left = "the run is complete" if st["done"] else (
                f"iteration {st['iteration']} is next" if st["iteration"] > it else f"still to measure: {st['pending']}")
            print(f"told {args.csv}; {left}")
        elif args.cmd == "retire":
            lab.retire(args.robot)
            print(f"retired {args.robot}")
        else:
            st = lab.status()
            print(f"{st['algorithm']}: iteration {st['iteration']} of {st['n_iterations']}"
                  f"{' (done)' if st['done'] else ''}; retired {st['retired'] or 'none'}")
            if not st["done"]:
                print("to run now:")
                print(lab.ask().to_string(index=False))
            if st["best"] is not None:
                print("best so far:")
                print(st["best"].to_string(index=False))
    except ValueError as e:  # LabStateError included: a message for the operator, not a traceback
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
