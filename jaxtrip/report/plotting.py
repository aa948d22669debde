"""Figures of simulated traces (PNG, no display needed).

Uses matplotlib's object API with the Agg canvas directly, so importing this module neither
needs a display nor changes the pyplot backend of an interactive session.
"""
from __future__ import annotations

import io as _io
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..io import atomic_write_bytes

__all__ = ["plot_panels", "save_png", "DPI"]

#: Resolution of saved figures.
DPI = 120


def _series(entry: Any) -> tuple[str | None, Any, dict]:
    if isinstance(entry, Mapping):
        style = dict(entry.get("style", {}))
        if "t" in entry:
            style["t"] = entry["t"]
        return entry.get("label"), entry["y"], style
    entry = tuple(entry)
    if len(entry) == 2:
        return entry[0], entry[1], {}
    if len(entry) == 3:
        return entry[0], entry[1], dict(entry[2] or {})
    raise ValueError(f"a series is (label, y) or (label, y, style), got {len(entry)} items")


def plot_panels(path: str | os.PathLike, t: Any, panels: Sequence[Mapping[str, Any]], *,
                title: str | None = None, xlabel: str = "time [s]", width: float = 9.0,
                panel_height: float = 2.3, dpi: int = DPI) -> Path:
    """Draw a vertical stack of panels sharing the time axis (:func:`panels_figure`) and save
    it as PNG (atomically). Returns ``path``."""
    fig = panels_figure(t, panels, title=title, xlabel=xlabel, width=width, panel_height=panel_height)
    return save_png(fig, path, dpi)


def panels_figure(t: Any, panels: Sequence[Mapping[str, Any]], *, title: str | None = None,
                  xlabel: str = "time [s]", width: float = 9.0, panel_height: float = 2.3):
    """A ``matplotlib.figure.Figure`` of a vertical stack of panels sharing the time axis.

    ``panels``: dicts with ``"title"`` (optional), ``"ylabel"`` (with units, e.g.
    ``"power [kW]"``), ``"series"``: ``[(label, y, style_kwargs), ...]`` (style optional; a
    ``"t"`` entry in it gives that series its own time vector, e.g. for sampled sensors; other
    entries go to ``Axes.plot``). Optional panel keys: ``"hlines"``: ``[(y, label, style), ...]``
    for limits, ``"spans"``: ``[(t0, t1, label), ...]`` shaded time windows, ``"where"``:
    ``[(mask, label), ...]`` shaded where a boolean series (on ``t``) holds, ``"secondary_y"``:
    ``(label, forward, inverse)`` a second y axis on the right (e.g. EMW for a pressure),
    ``"ylim"``: ``(lo, hi)``, ``"yscale"``: ``"log"``, ``"legend_loc"``. A long title is
    wrapped to the figure's width.
    """

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not panels:
        raise ValueError("plot_panels needs at least one panel")
    t = np.asarray(t)
    n = len(panels)
    fig = Figure(figsize=(width, panel_height * n + (0.5 if title else 0.2)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    for ax, panel in zip(axes, panels):
        labelled = False
        for entry in panel.get("series", ()):
            label, y, style = _series(entry)
            x = np.asarray(style.pop("t")) if "t" in style else t
            y = np.asarray(y)
            if y.shape[0] != x.shape[0]:
                raise ValueError(f"series {label!r} in panel {panel.get('title', '')!r} has {y.shape[0]} "
                                 f"samples but its time vector has {x.shape[0]}")
            ax.plot(x, y, label=label, **style)
            labelled |= bool(label) and not str(label).startswith("_")
        for entry in panel.get("hlines", ()):
            entry = tuple(entry)
            y0 = entry[0]
            label = entry[1] if len(entry) > 1 else None
            style = entry[2] if len(entry) > 2 else None
            kw = {"color": "k", "linestyle": ":", "linewidth": 1.0, **dict(style or {})}
            ax.axhline(float(y0), label=label, **kw)
            labelled |= bool(label)
        for t0, t1, label in panel.get("spans", ()):
            ax.axvspan(float(t0), float(t1), color="C2", alpha=0.12, label=label)
            labelled |= bool(label)
        for mask, label in panel.get("where", ()):
            mask = np.asarray(mask, bool)
            if mask.any():
                ax.fill_between(t, 0, 1, where=mask, transform=ax.get_xaxis_transform(), color="C3", alpha=0.2,
                                linewidth=0, label=label)
                labelled |= bool(label)
        if panel.get("secondary_y") is not None:
            label2, forward, inverse = panel["secondary_y"]
            ax.secondary_yaxis("right", functions=(forward, inverse)).set_ylabel(label2)
        if panel.get("title"):
            ax.set_title(panel["title"], fontsize="medium")
        if panel.get("ylabel"):
            ax.set_ylabel(panel["ylabel"])
        if panel.get("yscale"):
            ax.set_yscale(panel["yscale"])
        if panel.get("ylim") is not None:
            ax.set_ylim(*panel["ylim"])
        ax.grid(True, alpha=0.35)
        if labelled:
            ax.legend(loc=panel.get("legend_loc", "best"), fontsize="small")
    axes[-1].set_xlabel(xlabel)
    if t.size and np.min(t) < np.max(t):
        axes[-1].set_xlim(float(np.min(t)), float(np.max(t)))
    if title:
        fig.suptitle(_wrapped(title, int(11.5 * width)))   # about 10 px a character at 120 dpi
    return fig


def _wrapped(title: str, width: int) -> str:
    """``title`` in lines of at most about ``width`` characters, broken after a comma or a
    colon (so that ``Tp 12 s`` stays on one line), else at spaces."""
    import re
    import textwrap

    lines: list[str] = []
    for piece in re.split(r"(?<=[,:]) ", title):
        if lines and len(lines[-1]) + 1 + len(piece) <= width:
            lines[-1] += " " + piece
        else:
            lines += textwrap.wrap(piece, width) or [""]
    return "\n".join(lines)


def save_png(fig: Any, path: str | os.PathLike, dpi: int = DPI) -> Path:
    """Write a matplotlib figure to ``path`` as PNG, atomically; returns ``path``."""
    buf = _io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    return atomic_write_bytes(path, buf.getvalue())
