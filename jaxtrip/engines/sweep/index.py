"""The lazy scenario index: the product of a sweep's axes (and seeds) without its rows.
:func:`_build_index` makes it from the ``[sweep]`` table; any column of any set of scenarios is
computed from a scenario's digits, and :func:`expand_grid` builds the whole grid DataFrame."""
from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from ...config import RunConfig, get_param
from ...model.params import MODES, mode_mpd
from .columns import SUMMARY_COLUMNS
from .spec import NAMED_AXES, _Axis, _parse_sweep


def _mode_name(active: float, cmc: float, mpd_on: float = 0.0) -> str:
    for name, (a, c) in MODES.items():
        if float(a) == float(active) and float(c) == float(cmc) and mode_mpd(name) == float(mpd_on):
            return name
    return "custom"


def _column_values(col: str, values: Sequence) -> Any:
    """``values`` as one column of the grid DataFrame, with the dtype pandas infers for it when
    the grid is built row by row (as it was before the lazy index, so the grid and the
    fingerprint it feeds stay identical): a numpy array, or a pandas extension array (str)."""
    import pandas as pd

    s = pd.DataFrame([{col: v} for v in values], columns=[col])[col]
    return s.to_numpy() if isinstance(s.dtype, np.dtype) else s.array


@dataclasses.dataclass
class _Factor:
    """One factor of the scenario product: an axis, a zip group (several columns moving
    together) or the seeds. ``arrays[col][d]`` is column ``col`` at digit ``d``; a seed count is
    kept as ``start + d`` (``arrays`` None) so that 10^8 seeds take no memory."""

    cols: tuple[str, ...]
    n: int
    arrays: dict[str, Any] | None
    start: int = 0

    def take(self, col: str, digits: np.ndarray):
        if self.arrays is None:
            return np.int64(self.start) + np.asarray(digits, dtype=np.int64)
        return self.arrays[col].take(digits)


class _Index:
    """The scenario grid without its rows: the product of the factors (the first varies
    slowest, seeds last) plus the constant columns. Scenario ``i`` has digit
    ``(i // stride_f) % n_f`` in factor ``f``; any column of any set of scenarios is computed
    from that, so counting, grouping, chunking and validating never build the grid."""

    def __init__(self, factors: list[_Factor], const: dict[str, Any], columns: list[str]):
        self.factors = factors
        self.const = const
        self.columns = columns
        self.where = {c: i for i, f in enumerate(factors) for c in f.cols}
        sizes = [f.n for f in factors]
        self.strides = [math.prod(sizes[i + 1:]) for i in range(len(sizes))]
        self.n = math.prod(sizes)

    @property
    def n_seeds(self) -> int:
        return self.factors[-1].n

    def digits(self, fi: int, idx: np.ndarray) -> np.ndarray:
        return (np.asarray(idx, dtype=np.int64) // self.strides[fi]) % self.factors[fi].n

    def column(self, col: str, idx: np.ndarray):
        """Column ``col`` of the scenarios ``idx`` (numpy or pandas extension array)."""
        fi = self.where.get(col)
        if fi is None:
            return self.const[col].take(np.zeros(len(idx), dtype=np.int64))
        return self.factors[fi].take(col, self.digits(fi, idx))

    def values(self, col: str):
        """The values column ``col`` takes, as a Series with each factor digit once (every
        value of the grid's column, without the repetitions)."""
        import pandas as pd

        fi = self.where.get(col)
        if fi is None:
            return pd.Series(self.const[col])
        f = self.factors[fi]
        return pd.Series(f.take(col, np.arange(f.n, dtype=np.int64)))

    def frame(self):
        """The whole grid DataFrame (index ``scenario``): memory grows with the scenario count,
        so only a run that computes builds it."""
        import pandas as pd

        idx = np.arange(self.n, dtype=np.int64)
        df = pd.DataFrame({c: self.column(c, idx) for c in self.columns}, columns=self.columns)
        df.index = pd.RangeIndex(len(df), name="scenario")
        return df


def _build_index(cfg: RunConfig) -> tuple[_Index, list[_Axis], dict]:
    """(lazy scenario index, axes, options) of ``cfg``'s [sweep] table; raises ``ConfigError``
    for an invalid table. Costs the number of axis values, not of scenarios."""
    axes, zips, seeds, options = _parse_sweep(cfg)
    by_col = {a.column: a for a in axes}
    zip_of = {c: i for i, g in enumerate(zips) for c in g}
    factors: list[_Factor] = []
    done: set[int] = set()
    for a in axes:
        if a.column in zip_of:
            gi = zip_of[a.column]
            if gi in done:
                continue
            done.add(gi)
            cols = zips[gi]
        else:
            cols = [a.column]
        n = len(by_col[cols[0]].values)
        factors.append(_Factor(tuple(cols), n, {c: _column_values(c, by_col[c].values) for c in cols}))
    if isinstance(seeds, range):
        factors.append(_Factor(("seed",), len(seeds), None, seeds.start))
    else:
        factors.append(_Factor(("seed",), len(seeds), {"seed": _column_values("seed", list(seeds))}))
    base = cfg.params
    const: dict[str, Any] = {"mode": _mode_name(float(np.asarray(base.control.active)),
                                                float(np.asarray(base.control.cmc_free)),
                                                float(np.asarray(base.mpd.on)))}
    for col, key in NAMED_AXES.items():
        if key:
            const[col] = float(get_param(base, key))
    extra = [a.column for a in axes if a.column not in NAMED_AXES]
    columns = [c for c in SUMMARY_COLUMNS if c != "scenario"] + extra
    swept = {c for f in factors for c in f.cols}
    const = {c: _column_values(c, [v]) for c, v in const.items() if c not in swept}
    return _Index(factors, const, columns), axes, options


def _grid(cfg: RunConfig):
    """(grid DataFrame, axes, options); the grid has every scenario as a row (built here:
    memory grows with the scenario count, see :func:`_build_index` for the lazy form)."""
    index, axes, options = _build_index(cfg)
    return index.frame(), axes, options


def expand_grid(cfg: RunConfig):
    """The scenarios of ``cfg``'s [sweep] table as a ``pandas.DataFrame``, one row per scenario
    (index ``scenario``): columns mode, v_peak, a_peak, Hs, Tp, seed, zeta, omega_b (base values
    where not swept), then any other swept parameter by its dotted name. Raises
    :class:`~jaxtrip.config.ConfigError` for an invalid [sweep] table (no model checks: see
    :func:`plan_sweep`)."""
    return _grid(cfg)[0]
