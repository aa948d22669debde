"""The result files of a finished sweep: ``summary.csv`` (and ``.parquet``), ``tables.md``,
``fit.json``, the figures and ``manifest.json``."""
from __future__ import annotations

import io as _io
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .plan import SweepPlan


def _write_outputs(plan: SweepPlan, df, out: Path, extra: dict) -> None:
    from ...io import atomic_write_bytes, atomic_write_json, atomic_write_text, write_manifest
    # the submodules, not the package face (no circle); looked up at call time, so a test may
    # replace tables.tables_markdown
    from .figures import write_figures
    from .summary import quadratic_fits, summarise
    from .tables import tables_markdown

    atomic_write_text(out / "summary.csv", df.to_csv(index=False, na_rep=""))
    try:
        import pyarrow  # noqa: F401

        buf = _io.BytesIO()
        df.to_parquet(buf, index=False)
        atomic_write_bytes(out / "summary.parquet", buf.getvalue())
    except ImportError:
        pass
    kinds = tuple(dict.fromkeys(plan.tables + plan.figures))
    tables = summarise(df, plan.tables)
    title = plan.cfg.title or f"Sweep {plan.cfg.name}"
    atomic_write_text(out / "tables.md", tables_markdown(tables, df, title))
    if "acceleration" in kinds:
        fits = tables["acceleration_fit"] if "acceleration_fit" in tables else None
        fits = fits.to_dict("records") if fits is not None else quadratic_fits(df)
        atomic_write_json(out / "fit.json", {
            "model": "dp_bh_bar = c0 + c1 * a_peak + c2 * a_peak^2 (least squares over every seed)",
            "units": {"dp_bh_bar": "bar", "a_peak": "m/s^2", "c0": "bar", "c1": "bar/(m/s^2)",
                      "c2": "bar/(m/s^2)^2"},
            "fits": fits})
    figs = write_figures(df, out, plan.figures, tables, plan.cfg.title)
    extra = dict(extra, figures=[p.name for p in figs])
    write_manifest(out / "manifest.json", extra)
