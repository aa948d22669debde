"""Wave scatter diagrams: the shipped one (:data:`DEFAULT_SCATTER`), reading a CSV
(:func:`load_scatter`) and the JONSWAP Tz -> Tp factor (:func:`tz_to_tp_factor`)."""
from __future__ import annotations

import csv
import dataclasses
import math
import os
from pathlib import Path
from typing import Any

#: The shipped scatter diagram (``scatter = "default"``).
DEFAULT_SCATTER = Path(__file__).resolve().parents[2] / "data" / "scatter_north_atlantic.csv"


def tz_to_tp_factor(gamma: float = 3.3) -> float:
    """Tp / Tz for the JONSWAP spectrum of peak enhancement ``gamma`` (DNV-RP-C205 3.5.5):
    ``Tz / Tp = 0.6673 + 0.05037 gamma - 0.006230 gamma^2 + 0.0003341 gamma^3`` (valid for
    1 <= gamma <= 7); 1.286 at gamma = 3.3."""
    g = float(gamma)
    return 1.0 / (0.6673 + 0.05037 * g - 0.006230 * g * g + 0.0003341 * g ** 3)


@dataclasses.dataclass(frozen=True)
class Scatter:
    """A wave scatter diagram: ``bins`` (DataFrame: Hs_m, Tp_s, T_file_s, probability; the
    probabilities sum to 1), the period the file gave (``"Tz"`` or ``"Tp"``), the Tp / Tz factor
    used (1 for a Tp file), the file's ``#`` comment lines (its source) and its path."""

    bins: Any
    period: str
    tp_factor: float
    comments: tuple[str, ...]
    path: str
    weight_column: str


def load_scatter(path: str | os.PathLike, gamma: float = 3.3, key: str = "operability.scatter") -> Scatter:
    """Read a scatter-diagram CSV (format in the module docstring) into a :class:`Scatter`;
    raises ``ConfigError`` naming ``key`` for a missing or malformed file."""
    import pandas as pd

    from ...config import ConfigError

    p = Path(path)
    shown = str(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(key, shown, "scatter diagram file not found") from None
    except IsADirectoryError:
        raise ConfigError(key, shown, "is a directory, not a CSV file") from None
    except UnicodeDecodeError:
        raise ConfigError(key, shown, "cannot read the scatter diagram: not UTF-8 text") from None
    except OSError as e:
        raise ConfigError(key, shown, f"cannot read the scatter diagram: {e.strerror or e}") from None
    comments: list[str] = []
    body: list[tuple[int, str]] = []
    for i, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            if not body:
                comments.append(s.lstrip("#").strip())
            continue
        body.append((i, s))
    if not body:
        raise ConfigError(key, shown, "malformed scatter diagram: no header line (expected Hs_m,Tz_s,occurrences "
                          "or Hs_m,Tp_s,occurrences)")
    hline, header = body[0]
    cols = [c.strip() for c in next(csv.reader([header]))]
    low = [c.lower() for c in cols]

    def col(*names: str) -> int | None:
        hits = [i for i, c in enumerate(low) if c in names]
        if len(hits) > 1:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: column "
                              f"{cols[hits[1]]!r} appears twice")
        return hits[0] if hits else None

    i_h = col("hs_m")
    i_tz, i_tp = col("tz_s"), col("tp_s")
    i_occ, i_prob = col("occurrences"), col("probability")
    expect = "expected the header Hs_m,Tz_s,occurrences or Hs_m,Tp_s,occurrences (or probability)"
    if i_h is None:
        raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: no Hs_m column; {expect}, got {header!r}")
    if (i_tz is None) == (i_tp is None):
        raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: need exactly one period column, "
                          f"Tz_s or Tp_s; got {header!r}")
    if (i_occ is None) == (i_prob is None):
        raise ConfigError(key, shown, f"malformed scatter diagram: line {hline}: need exactly one weight column, "
                          f"occurrences or probability; got {header!r}")
    i_t = i_tz if i_tz is not None else i_tp
    i_w = i_occ if i_occ is not None else i_prob
    rows = []
    seen: dict[tuple[float, float], int] = {}
    for ln, s in body[1:]:
        vals = [v.strip() for v in next(csv.reader([s]))]
        if len(vals) != len(cols):
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: {len(vals)} fields, "
                              f"the header has {len(cols)}")
        try:
            h, t, w = float(vals[i_h]), float(vals[i_t]), float(vals[i_w])
        except ValueError:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: not a number in {s!r}") from None
        if not (math.isfinite(h) and math.isfinite(t) and math.isfinite(w)):
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: values must be finite")
        if h < 0 or t <= 0:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: need Hs >= 0 m and a period "
                              f"> 0 s, got {s!r}")
        if w < 0:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: negative {cols[i_w]}")
        if (h, t) in seen:
            raise ConfigError(key, shown, f"malformed scatter diagram: line {ln}: the bin (Hs {h:g} m, "
                              f"{cols[i_t]} {t:g}) is already on line {seen[(h, t)]}")
        seen[(h, t)] = ln
        rows.append((h, t, w))
    if not rows:
        raise ConfigError(key, shown, "malformed scatter diagram: no bins after the header")
    total = sum(w for _, _, w in rows)
    if not total > 0:
        raise ConfigError(key, shown, f"malformed scatter diagram: the {cols[i_w]} sum to 0")
    period = "Tz" if i_tz is not None else "Tp"
    fac = tz_to_tp_factor(gamma) if period == "Tz" else 1.0
    bins = pd.DataFrame({"Hs_m": [r[0] for r in rows], "Tp_s": [r[1] * fac for r in rows],
                         "T_file_s": [r[1] for r in rows], "probability": [r[2] / total for r in rows]})
    return Scatter(bins=bins, period=period, tp_factor=fac, comments=tuple(comments), path=shown,
                   weight_column=cols[i_w])

