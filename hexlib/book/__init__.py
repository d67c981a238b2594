"""Notebook layer: helpers used only by the notebooks (the core library never imports this package).

* :func:`setup` - the one set-up call of every notebook: display style, output folders, ``save`` /
  ``save_csv``, the run's start time (which outputs are this run's) and its compute timer;
* :func:`smoke_mode` - true when ``HEXLIB_SMOKE=1`` (set by ``make test``): notebooks shrink their
  sizes and write under ``build/smoke/`` instead of over the committed full-scale outputs;
* :func:`report_outputs` - the size-independent check nbval compares: which of the notebook's
  figures and CSV files this run wrote;
* :func:`output_writers` - ``save(fig, name)`` and ``save_csv(df, name)`` into the notebook's folders;
* :meth:`NotebookRun.overlap_report` - how many robots the swarms of a study share, the table each
  atlas-study notebook opens with.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping
from numbers import Integral
from pathlib import Path

__all__ = ["setup", "NotebookRun", "smoke_mode", "report_outputs", "output_writers", "SMOKE_ENV"]

SMOKE_ENV = "HEXLIB_SMOKE"


def smoke_mode() -> bool:
    """``HEXLIB_SMOKE=1``: run at smoke size. Any other non-empty value is an error (no silent typo)."""
    v = os.environ.get(SMOKE_ENV, "")
    if v not in ("", "0", "1"):
        raise ValueError(f"{SMOKE_ENV}={v!r}: valid values are '1' (smoke run) or '0' / unset (full run)")
    return v == "1"


def report_outputs(prefix: str, results_dir, fig_dir, since: float) -> None:
    """Print the names of the files starting with ``prefix`` written since ``since``.

    ``since`` is a ``time.time()`` stamp taken when the notebook started. Raises if the notebook
    wrote nothing or a written file is empty, so the check can fail. Only names are printed, so
    the output is the same at smoke and at full size.
    """
    names = []
    for d in (Path(results_dir), Path(fig_dir)):
        if not d.is_dir():
            raise FileNotFoundError(f"output folder {d} does not exist: the notebook did not write into it")
        for p in sorted(d.glob(f"{prefix}*")):
            st = p.stat()
            if st.st_mtime + 1.0 < since:
                continue  # left over from an earlier run, not written now
            if st.st_size == 0:
                raise ValueError(f"{p} was written empty")
            names.append(f"{d.name}/{p.name}")
    if not names:
        raise RuntimeError(f"no file {prefix}* was written to {results_dir} or {fig_dir} by this run")
    print(f"{len(names)} outputs written:")
    for n in names:
        print("  " + n)
    # nothing is returned: a displayed return value would differ between the kernels nbval and papermill use


def output_writers(fig_dir, results_dir):
    """``(save, save_csv)``: write a figure (PNG, 120 dpi, tight) or a table (CSV, no index) by file name into
    ``fig_dir`` / ``results_dir``, creating the folders."""
    fig_dir, results_dir = Path(fig_dir), Path(results_dir)
    fig_dir.mkdir(parents=True, exist_ok=True)
    results_dir.mkdir(parents=True, exist_ok=True)

    def save(fig, name):
        fig.savefig(fig_dir / name, dpi=120, bbox_inches="tight")

    def save_csv(df, name, index=False):
        df.to_csv(results_dir / name, index=index)

    return save, save_csv


class NotebookRun:
    """What :func:`setup` returns: the notebook's output folders and writers, and its clocks."""

    def __init__(self, prefix: str, fig_dir, results_dir):
        self.prefix = prefix
        self.fig_dir, self.results_dir = Path(fig_dir), Path(results_dir)
        self.save, self.save_csv = output_writers(self.fig_dir, self.results_dir)
        self.started_wall = time.time()  # outputs written after this are this run's
        self._t0 = time.perf_counter()

    def elapsed_s(self) -> float:
        """Seconds since :func:`setup`."""
        return time.perf_counter() - self._t0

    def report_outputs(self) -> None:
        """:func:`report_outputs` of this notebook's prefix and folders since :func:`setup`."""
        report_outputs(self.prefix, self.results_dir, self.fig_dir, since=self.started_wall)

    def overlap_report(self, pools, n_robots, seeds):
        """How independent the swarms of this notebook's study are: one :func:`hexlib.studies.swarm_overlap`
        row per pool, swarm size and seed set, saved as ``{prefix}swarm_overlap.csv`` and returned.

        ``pools``: a pool name or a list of them; ``n_robots``: a swarm size or a list of sizes; ``seeds``:
        the study's seeds, or a mapping stage name -> seeds (the rows then end with a ``stage`` column).
        Rows run over pools, then sizes, then seed sets.
        """
        import pandas as pd

        from ..studies import swarm_overlap

        pools = [pools] if isinstance(pools, str) else list(pools)
        sizes = [n_robots] if isinstance(n_robots, Integral) else list(n_robots)
        stages = [(k, list(v)) for k, v in seeds.items()] if isinstance(seeds, Mapping) else [(None, list(seeds))]
        rows = [swarm_overlap(p, n, s) if stage is None else dict(swarm_overlap(p, n, s), stage=stage)
                for p in pools for n in sizes for stage, s in stages]
        table = pd.DataFrame(rows)
        self.save_csv(table, f"{self.prefix}swarm_overlap.csv")
        return table


def setup(prefix: str, fig_dir, results_dir, *, precision: int = 3, max_colwidth: int | None = None) -> NotebookRun:
    """Set a notebook up: figure and table display style, output folders, writers and clocks.

    ``prefix`` (e.g. ``"05_"``) starts the name of every file the notebook writes. Figures show at
    90 dpi and are saved at 120 dpi; tables show ``precision`` decimals.
    """
    import matplotlib.pyplot as plt
    import pandas as pd

    if not (isinstance(prefix, str) and len(prefix) == 3 and prefix[:2].isdigit() and prefix[2] == "_"):
        raise ValueError(f"prefix={prefix!r}: expected the notebook number and an underscore, e.g. '05_'")
    plt.rcParams["figure.dpi"] = 90
    pd.set_option("display.precision", precision)
    if max_colwidth is not None:
        pd.set_option("display.max_colwidth", max_colwidth)
    return NotebookRun(prefix, fig_dir, results_dir)
