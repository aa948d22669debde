"""The well schematic as a figure (``jaxtrip check CONFIG --figure well.png``): the annulus' outer
wall (riser, casings and liners, open hole) and the string (BHA, heavy-weight pipe, drill pipe)
at their initial positions, to scale in depth (the radii exaggerated, in inches), with each
section's diameter and bottom depth written beside it."""
from __future__ import annotations

import math
import os

from ..model.derived_grid import sections_of, string_profile

__all__ = ["well_figure"]

_IN = 0.0254


def _radius_in(area: float) -> float:
    return math.sqrt(area / math.pi) / _IN


def well_figure(params, path: str | os.PathLike, *, title: str = "") -> None:
    """Draw ``params.well`` (any well: a schematic or the thesis's one hole) to a PNG file."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = params.well
    sch = sections_of(w)
    td = float(w.L_d) + float(w.L_bb)
    fig, ax = plt.subplots(figsize=(6.0, 8.0))
    top = 0.0
    for i, (bottom, area) in enumerate(sch.wall):
        bottom = td if i == len(sch.wall) - 1 else bottom
        r = _radius_in(area)
        ax.plot([-r, -r], [top, bottom], color="0.25", lw=2.0)
        ax.plot([r, r], [top, bottom], color="0.25", lw=2.0)
        ax.fill_betweenx([top, bottom], -r, r, color="tab:brown", alpha=0.12, lw=0)
        ax.annotate(f"{2 * r:.3g} in to {bottom:.0f} m", (r, bottom), xytext=(4, -2), textcoords="offset points",
                    fontsize=8, va="bottom")
        top = bottom
    if sch.shoe > 0:
        r = _radius_in(next(a for x, a in sch.wall if x >= sch.shoe - 1e-6))
        ax.plot([-r - 0.6, -r], [sch.shoe, sch.shoe], color="k", lw=2.5)
        ax.plot([r, r + 0.6], [sch.shoe, sch.shoe], color="k", lw=2.5)
    for t, b, A_o, A_i, _ in string_profile(sch, w):
        ro, ri = _radius_in(A_o), _radius_in(A_i)
        ax.fill_betweenx([t, b], -ro, ro, color="tab:blue", alpha=0.75, lw=0)
        ax.fill_betweenx([t, b], -ri, ri, color="white", lw=0)
        ax.annotate(f"{2 * ro:.3g} x {2 * ri:.3g} in, {b - t:.0f} m", (-ro, b), xytext=(-4, -2),
                    textcoords="offset points", fontsize=8, ha="right", va="bottom", color="tab:blue")
    ax.set_ylim(td * 1.02, -td * 0.02)
    r_max = max(_radius_in(a) for _, a in sch.wall)
    ax.set_xlim(-2.2 * r_max, 2.2 * r_max)
    ax.set_xlabel("radius [in] (exaggerated)")
    ax.set_ylabel("depth below the rig floor [m]")
    ax.set_title(title or "well schematic: wall (brown), string (blue), last shoe (black)", fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
