"""The figure of a tuning run, tuning.png: loss, soft delta p, every tuned parameter and the
trip time against the optimisation step, one line per fit."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from .labels import _short, _unit
from .spec import TuneSpec


def _plot(path: Path, fits: Mapping[str, dict], names: Sequence[str], spec: TuneSpec, title: str) -> Path:
    from ...report import plotting

    steps_max = max(len(f["history"]) for f in fits.values())
    t = np.arange(steps_max, dtype=float)
    styles = ["-", "--", ":", "-."]

    def series(key):
        out = []
        for j, (label, f) in enumerate(fits.items()):
            y = np.array([r[key] for r in f["history"]], float)
            out.append((label, y, {"t": np.array([r["step"] for r in f["history"]], float),
                                   "ls": styles[j % len(styles)], "marker": ".", "lw": 1.2}))
        return out

    panels = [{"title": "training loss", "ylabel": "loss J [bar]", "series": series("loss_bar")},
              {"title": "soft delta p (training batch mean)", "ylabel": "soft_dp [bar]", "series": series("soft_dp_bar")}]
    for n, a, b in zip(names, spec.lo, spec.hi):
        u = _unit(n)
        extra = " (and <= the 10 Hz sampling limit at the current zeta)" if n == "control.omega_b" else ""
        panels.append({"title": f"{_short(n)} (range [{a:g}, {b:g}]{(' ' + u) if u else ''}{extra})",
                       "ylabel": f"{_short(n)}" + (f" [{u}]" if u else " [-]"), "series": series(_short(n))})
    panels.append({"title": "trip time (t3 - t0)", "ylabel": "trip time [s]", "series": series("trip_time_s")})
    return plotting.plot_panels(path, t, panels, title=title, xlabel="optimisation step", panel_height=2.0)
