"""Notebook layer: helpers used only by the notebooks (the core library never imports this package).

* :func:`smoke_mode` - true when ``HEXLIB_SMOKE=1`` (set by ``make test``): notebooks shrink their
  sizes and write under ``build/smoke/`` instead of over the committed full-scale outputs;
* :func:`report_outputs` - the size-independent check nbval compares: which of the notebook's
  figures and CSV files this run wrote;
* :func:`output_writers` - ``save(fig, name)`` and ``save_csv(df, name)`` into the notebook's folders.
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["smoke_mode", "report_outputs", "output_writers", "SMOKE_ENV"]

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

    def save_csv(df, name):
        df.to_csv(results_dir / name, index=False)

    return save, save_csv
