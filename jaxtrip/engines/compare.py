"""Overlay the traces of several simulate runs (``jaxtrip compare RUN_DIR RUN_DIR ...``).

Each run folder is one ``jaxtrip simulate`` output (``trace.csv`` and ``manifest.json``; sweep
folders hold no trace). One labelled figure, four panels sharing the time axis: bottom-hole
pressure relative to static [bar], tripping velocity [m/s], drive power [kW] and hook load
[kN]. A run is labelled by its folder name plus what its manifest says (mode, Hs, Tp, seed);
``--label`` overrides. Panels a trace lacks (e.g. a ``string_well`` run has no drive power)
are drawn from the runs that have them. When a run has the MPD topside's columns
(``mpd.rcd``), the panels are the managed-pressure set (:data:`MPD_PANELS`): bottom-hole
pressure, choke pressure (gauge), choke opening, back-pressure pump rate and the rig heave.
``t_range`` shows a part of the runs (a connection).
"""
from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..config import ConfigError

__all__ = ["PANELS", "MPD_PANELS", "compare_runs"]

#: (trace column, panel title, y label) of each panel, top to bottom.
PANELS = (
    ("p_bh_rel_bar", "bottom-hole pressure relative to static", "p_bh - p_static [bar]"),
    ("v_trip_m_s", "tripping velocity", "velocity [m/s]"),
    ("power_kW", "drawworks motor power", "power [kW]"),
    ("hook_load_kN", "hook load", "hook load [kN]"),
)
#: The panels when a run has the MPD topside (issue 16).
MPD_PANELS = (
    ("p_bh_rel_bar", "bottom-hole pressure relative to static", "p_bh - p_static [bar]"),
    ("p_choke_bar", "choke pressure (gauge)", "p_c [bar]"),
    ("choke_opening", "choke opening", "opening [-]"),
    ("q_bpp_m3_s", "back-pressure pump rate", "q_bpp [m^3/s]"),
    ("z_rig_m", "rig heave", "z_rig [m]"),
)


def _label_bits(run: Path) -> list[str]:
    """What a run's folder says about it: its name, then its mode, Hs, Tp and seed (from
    ``manifest.json`` and ``config.resolved.toml``)."""
    man = run / "manifest.json"
    bits = [run.name]
    if man.is_file():
        m = json.loads(man.read_text())
        bits += [str(m["mode"])] if m.get("mode") else []
        cfg = run / "config.resolved.toml"
        if cfg.is_file():
            import tomllib

            d = tomllib.loads(cfg.read_text())
            waves = d.get("waves", {})
            if "Hs" in waves:
                bits.append(f"Hs {waves['Hs']:g} m")
            if "Tp" in waves:
                bits.append(f"Tp {waves['Tp']:g} s")
        if m.get("seed") is not None:
            bits.append(f"seed {m['seed']}")
    return bits


def _labels(runs: Sequence[Path]) -> tuple[list[str], str]:
    """One legend label per run and what every run shares (for the title): each label is the
    folder's name and what differs between the runs, leaving out a mode its name already
    says (``ch7_active``, not ``ch7_active, active``)."""
    bits = [_label_bits(r) for r in runs]
    shared = [b for b in bits[0][1:] if all(b in other[1:] for other in bits[1:])] if len(runs) > 1 else []
    labels = [", ".join([b[0], *[x for x in b[1:] if x not in shared and x not in b[0]]]) for b in bits]
    return labels, ", ".join(shared)


def compare_runs(runs: Sequence[str | Path], out: str | Path, *, labels: Sequence[str] | None = None,
                 title: str | None = None, t_range: Sequence[float] | None = None) -> Path:
    """Draw the traces of ``runs`` (simulate output folders) into one PNG at ``out``; returns
    its path; ``t_range`` = (t0, t1) [s] draws that part only. Raises a one-line
    :class:`~jaxtrip.config.ConfigError` for a folder without a trace, a trace without any of
    the panels' columns, a label count that does not match, or a bad time range."""
    from ..io import read_trace_csv
    from ..report.plotting import plot_panels

    runs = [Path(r) for r in runs]
    if labels is not None and len(labels) != len(runs):
        raise ConfigError("--label", list(labels), f"give one label per run ({len(runs)} runs)")
    traces = []
    for r in runs:
        tr = r / "trace.csv"
        if not tr.is_file():
            raise ConfigError("RUN_DIR", str(r), "holds no trace.csv (compare takes `jaxtrip simulate` output "
                              "folders; sweep folders have no trace)")
        traces.append(read_trace_csv(tr))
    names, shared = _labels(runs)
    names = list(labels) if labels is not None else names
    panels: list[dict[str, Any]] = []
    if t_range is not None:
        t_range = [float(x) for x in t_range]
        if len(t_range) != 2 or not t_range[0] < t_range[1]:
            raise ConfigError("--t-range", t_range, "expected two times T0 < T1 [s]")
        keep = [(tr["t_s"] >= t_range[0]) & (tr["t_s"] <= t_range[1]) for tr in traces]
        traces = [{c: v[k] for c, v in tr.items()} for tr, k in zip(traces, keep)]
        if any(len(tr["t_s"]) == 0 for tr in traces):
            raise ConfigError("--t-range", t_range, "a run has no trace rows in this time range")
    def has(tr, col):   # a column with numbers (a non-MPD run's topside columns are NaN)
        return col in tr and bool(np.isfinite(tr[col]).any())

    chosen = MPD_PANELS if any(has(tr, "p_choke_bar") for tr in traces) else PANELS
    for col, ptitle, ylabel in chosen:
        legend = not panels                                  # the legend on the top panel only
        series = [(n if legend else f"_{n}", tr[col], {"t": tr["t_s"], "lw": 0.9, "color": f"C{i}"})
                  for i, (n, tr) in enumerate(zip(names, traces)) if has(tr, col)]
        if series:
            panels.append({"title": ptitle, "ylabel": ylabel, "series": series})
    if not panels:
        raise ConfigError("RUN_DIR", str(runs[0]), "its trace has none of the columns compared: "
                          + ", ".join(c for c, _, _ in chosen))
    t0 = min(float(tr["t_s"][0]) for tr in traces)
    t1 = max(float(tr["t_s"][-1]) for tr in traces)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return plot_panels(out, [t0, t1], panels,
                       title=title or f"Comparison of {len(runs)} runs" + (f" (all: {shared})" if shared else ""))
