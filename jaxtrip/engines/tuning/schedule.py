"""The gain schedule: Hs bands (membership, nearest band, label) and the per-band config
(``schedule_Hs_<lo>-<hi>.toml``) that ``jaxtrip simulate`` runs."""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .labels import _short


def _in_band(h: float, lo: float, hi: float, last: bool) -> bool:
    return lo <= h < hi or (last and h == hi)


def band_index(h: float, bands: Sequence[tuple[float, float]]) -> int:
    """Index of the band holding ``h`` (lo <= h < hi; the last band includes hi); outside every
    band, the nearest one."""
    for i, (a, b) in enumerate(bands):
        if _in_band(h, a, b, i == len(bands) - 1):
            return i
    dist = [max(a - h, h - b, 0.0) for a, b in bands]
    return int(np.argmin(dist))


def band_label(band: tuple[float, float]) -> str:
    return f"Hs {band[0]:g}-{band[1]:g}"


def schedule_toml(cfg, names: Sequence[str], values: Sequence[float], band: tuple[float, float],
                  fit_info: Mapping[str, Any] | None = None) -> str:
    """A compact config for ``jaxtrip simulate``: the base config's parameters that differ from
    the model defaults, the band's tuned values and Hs at the band's middle."""
    from ...config import params_to_dict, set_params, to_toml
    from ...model.params import Params

    hs = 0.5 * (band[0] + band[1])
    p = set_params(cfg.params, {**dict(zip(names, map(float, values))), "waves.Hs": hs})
    cur, dflt = params_to_dict(p), params_to_dict(Params())
    doc: dict[str, Any] = {}
    if cfg.mode:
        doc["mode"] = cfg.mode
    tag = f"{band[0]:g}-{band[1]:g}"
    close = "]" if fit_info and fit_info.get("last") else ")"
    doc["run"] = {"name": f"schedule_Hs_{tag}", "kind": "trip", "seed": int(cfg.seed),
                  "title": f"Trip with the tuned gain schedule, Hs band [{band[0]:g}, {band[1]:g}{close} m"}
    forced = set(names) | {"waves.Hs"}
    for g, fields in cur.items():
        diff = {}
        for k, v in fields.items():
            key = f"{g}.{k}"
            if cfg.mode and key in ("control.active", "control.cmc_free"):
                continue
            if key in forced or v != dflt[g][k]:
                diff[k] = v
        if diff:
            doc[g] = diff
    head = [f"# jaxtrip tune: gain schedule for Hs in [{band[0]:g}, {band[1]:g}{close} m",
            "# tuned: " + ", ".join(f"{_short(n)} = {float(v):.6g}" for n, v in zip(names, values))]
    if fit_info:
        head.append(f"# training Hs {fit_info.get('Hs')} m, seeds {fit_info.get('seeds')}, "
                    f"loss {fit_info.get('loss_start', float('nan')):.4f} -> {fit_info.get('loss_tuned', float('nan')):.4f} bar")
    head += ["# Hs is set to the band's middle; any Hs in the band: --set Hs=...",
             "# run: jaxtrip simulate <this file>"]
    return "\n".join(head) + "\n\n" + to_toml(doc)
