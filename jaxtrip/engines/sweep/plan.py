"""The plan of a sweep (:class:`SweepPlan`, :func:`plan_sweep`): its scenarios grouped by static
signature (one compiled program each) with their simulated durations, cut into chunks, and
every distinct cell validated, all without building the grid."""
from __future__ import annotations

import dataclasses
import itertools
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ...config import ALIASES, ConfigError, RunConfig, option_int, set_params, validate
from ...model.params import MODES, Params, mode_mpd
from .fingerprint import _fingerprint
from .index import _build_index, _Index
from .spec import DEFAULT_CHUNK, DEFAULT_MARGIN, HOLD_GAMMAS, _COLUMN_OF, _Axis, _derive_kinds, _is_static


@dataclasses.dataclass
class _Group:
    """The scenarios sharing one static signature (one compiled program): in every factor of
    the index either every digit (``None``) or the digits whose static values are this
    group's (``allowed``). Its scenario indices (ascending) are computed on demand, a slice at
    a time (:meth:`rows_slice`), or all at once (:attr:`rows`, for the summary)."""

    statics: dict            # static parameter values of this group (dotted -> value)
    params: Params           # base params with the statics and the duration set
    duration: float
    index: Any = dataclasses.field(repr=False)      # _Index
    allowed: list = dataclasses.field(repr=False)   # per factor: np.ndarray of digits, or None (all)
    _rows: Any = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def n(self) -> int:
        return math.prod(f.n if a is None else len(a) for f, a in zip(self.index.factors, self.allowed))

    def rows_slice(self, start: int, stop: int) -> np.ndarray:
        """Scenario indices ``start:stop`` of this group (its j-th scenario in the mixed radix
        of the allowed digits, mapped to the grid's radix)."""
        j = np.arange(start, stop, dtype=np.int64)
        out = np.zeros(len(j), dtype=np.int64)
        for fi in range(len(self.index.factors) - 1, -1, -1):
            a = self.allowed[fi]
            m = self.index.factors[fi].n if a is None else len(a)
            d = j % m
            j = j // m
            out += (d if a is None else a[d]) * self.index.strides[fi]
        return out

    @property
    def rows(self) -> np.ndarray:
        """Every scenario index of the group (memory grows with the group)."""
        if self._rows is None:
            self._rows = self.rows_slice(0, self.n)
        return self._rows


class _Chunks(Sequence):
    """The chunks of a plan, each ``(group index, scenario indices)``, computed on access:
    every group's scenarios in order, cut every ``size``. A sequence (len, [k], iteration), so
    10^8 scenarios in 390,625 chunks cost nothing until a chunk is computed."""

    def __init__(self, groups: Sequence[_Group], size: int):
        self.groups = list(groups)
        self.size = int(size)
        self.offsets = np.cumsum([0] + [-(-g.n // self.size) for g in self.groups])

    def __len__(self) -> int:
        return int(self.offsets[-1])

    def span(self, k: int) -> tuple[int, int, int]:
        """(group index, first, end) of chunk ``k`` within its group."""
        k = int(k)
        if k < 0:
            k += len(self)
        if not 0 <= k < len(self):
            raise IndexError(f"chunk {k} of {len(self)}")
        gi = int(np.searchsorted(self.offsets, k, side="right")) - 1
        first = (k - int(self.offsets[gi])) * self.size
        return gi, first, min(first + self.size, self.groups[gi].n)

    def length(self, k: int) -> int:
        _, first, end = self.span(k)
        return end - first

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        gi, first, end = self.span(k)
        return gi, self.groups[gi].rows_slice(first, end)

    def __iter__(self):
        for k in range(len(self)):
            yield self[k]


@dataclasses.dataclass
class SweepPlan:
    """What :func:`run_sweep` will compute: the scenario index, its groups and chunks (no JAX
    arrays). The index is the product of the axes, not its rows: counting, grouping, chunking
    and validating cost the number of axis values, so a dry run of 10^8 scenarios takes
    seconds. ``grid`` (the DataFrame of every scenario) and ``fingerprint`` (which hashes it)
    are built on first use, by a run that computes."""

    cfg: RunConfig
    index: Any                             # _Index
    axes: list                             # [_Axis]
    groups: list                           # [_Group]
    chunks: Any                            # _Chunks: [(group index, np.ndarray of scenario indices)]
    twin: bool
    chi_gammas: tuple
    chunk_size: int
    lanes: int
    tables: tuple
    figures: tuple
    max_scenarios: int | None = None       # [sweep] max_scenarios (None: not set)
    window_mean: bool = False              # [sweep] window_mean: summary column p_win_mean_rel_bar
    _grid_df: Any = dataclasses.field(default=None, repr=False, compare=False)
    _fp: str | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def grid(self):
        """The pandas DataFrame of every scenario (built on first use)."""
        if self._grid_df is None:
            self._grid_df = self.index.frame()
        return self._grid_df

    @property
    def fingerprint(self) -> str:
        """The run's identity (:func:`_fingerprint`, computed on first use)."""
        if self._fp is None:
            self._fp = _fingerprint(self)
        return self._fp

    @property
    def mpd(self) -> bool:
        """Some group compiles the MPD topside in (``mpd.rcd``): the outputs add its metrics."""
        return any(bool(g.params.mpd.rcd) for g in self.groups)

    @property
    def n_scenarios(self) -> int:
        return self.index.n

    @property
    def n_seeds(self) -> int:
        return self.index.n_seeds

    def describe(self, prefix: bool = True) -> str:
        n, seeds = self.n_scenarios, self.n_seeds
        lines = [(f"sweep '{self.cfg.name}': " if prefix else "") + f"{n} scenarios ({n // max(seeds, 1)} cells x "
                 f"{seeds} seeds) in {len(self.chunks)} chunk(s) of <= {self.chunk_size}, "
                 f"{len(self.groups)} compiled group(s); twin = {'on' if self.twin else 'off'}"
                 + (f", chi gammas {list(self.chi_gammas)}" if self.chi_gammas else "")]
        for i, grp in enumerate(self.groups):
            st = ", ".join(f"{k} = {v}" for k, v in grp.statics.items())
            lines.append(f"  group {i}: {grp.n} scenarios, {grp.duration:g} s simulated"
                         + (f" ({st})" if st else ""))
        if self.tables or self.figures:
            lines.append(f"  reports: tables {list(self.tables)}, figures {list(self.figures)}")
        return "\n".join(lines)


def _explicit(cfg: RunConfig, key: str) -> bool:
    """Whether the config file (or an override) set ``key`` (dotted or by its alias)."""
    raw = cfg.raw or {}
    names = {key} | {a for a, k in ALIASES.items() if k == key}
    if any(n in raw for n in names):
        return True
    g, f = key.split(".", 1)
    sub = raw.get(g)
    return isinstance(sub, Mapping) and f in sub


def _context(row: Mapping, varied: Sequence[str]) -> str:
    bits = [f"{c} = {row[c]}" for c in varied if c in row]
    return f" (sweep scenario {', '.join(bits)})" if bits else ""


def _row_values(row: Mapping, axes: Sequence[_Axis]) -> dict[str, Any]:
    """Dotted parameter values of one scenario row (the mode expanded into its flags)."""
    vals: dict[str, Any] = {}
    for a in axes:
        v = row[a.column]
        if a.key is None:
            act, cmc = MODES[v]
            vals["control.active"], vals["control.cmc_free"] = float(act), float(cmc)
            vals["mpd.on"] = mode_mpd(v)
        else:
            vals[a.key] = v.item() if hasattr(v, "item") else v
    return vals


def plan_sweep(cfg: RunConfig, *, chunk_size: int | None = None, lanes: int | None = None) -> SweepPlan:
    """Expand and validate a sweep without compiling and without building its grid: the
    [sweep] table, then every distinct parameter combination of the axes (each cell once,
    whatever the seed count) through :func:`jaxtrip.config.validate` (built-in and registered
    checks), the CFL limit (:func:`jaxtrip.model.downhole.check_cfl`) and the reference feasibility
    (:func:`jaxtrip.model.reference.check_reference`). Raises ``ConfigError`` naming the key. The
    cost grows with the number of cells and groups, not of scenarios (seeds are a range)."""
    index, axes, options = _build_index(cfg)
    varied = [a.column for a in axes if len(set(map(str, a.values))) > 1]
    chunk = chunk_size if chunk_size is not None else options.get("chunk_size", DEFAULT_CHUNK)
    chunk = option_int("--chunk-size", chunk, 1)
    lanes = lanes if lanes is not None else options.get("lanes")
    if lanes is not None:
        lanes = option_int("sweep.lanes", lanes, 1)
    seen = {c: index.values(c) for c in ("v_peak", "a_peak", "Hs")}   # each value once
    hold = bool((seen["v_peak"] <= 0).any())
    chi = set(options.get("chi_gammas", ()))
    if hold:
        chi |= set(HOLD_GAMMAS)
    chi_gammas = tuple(sorted(chi))
    tables = options.get("tables")
    figures = options.get("figures")
    if tables is None and figures is None:
        tables = figures = _derive_kinds(seen, options.get("twin", False))
    elif tables is None:
        tables = figures
    elif figures is None:
        figures = tables
    twin = options.get("twin", "persistence" in tables or "persistence" in figures)
    margin = options.get("duration_margin", DEFAULT_MARGIN)

    groups = _plan_groups(cfg, index, axes, margin)
    _validate_cells(cfg, index, axes, groups, varied)
    if lanes is None:
        lanes = _default_lanes(max(g.n for g in groups))
    return SweepPlan(cfg=cfg, index=index, axes=axes, groups=groups, chunks=_Chunks(groups, chunk), twin=bool(twin),
                     chi_gammas=chi_gammas, chunk_size=chunk, lanes=lanes, tables=tuple(tables),
                     figures=tuple(figures), max_scenarios=options.get("max_scenarios"),
                     window_mean=bool(options.get("window_mean", False)))


def _plan_groups(cfg: RunConfig, index: _Index, axes: Sequence[_Axis], margin: float) -> list[_Group]:
    """The groups by static signature, in the order of their first scenario, each with its
    simulated duration: ``ceil(max t_end + margin)`` over its scenarios (t_end the end of the
    whole trip), raised to an explicit ``sim.duration``. A signature is one static value per
    factor holding static axes, so a group is a product of allowed digits; t_end depends on
    the trip columns only, so it is evaluated over the combinations of the factors holding
    them (the same values as over every scenario, without the seeds)."""
    from ...model.reference import make_reference, trip_duration

    base = cfg.params
    static_axes = [a for a in axes if a.key is not None and _is_static(a.key)]
    per_factor = []     # (factor index, static columns, [(static values, digits)] in order of first digit)
    for fi, f in enumerate(index.factors):
        scols = [a.column for a in static_axes if a.column in f.cols]
        if not scols:
            continue
        by_sig: dict[tuple, list[int]] = {}
        for d in range(f.n):
            by_sig.setdefault(tuple(f.arrays[c][d] for c in scols), []).append(d)
        per_factor.append((fi, scols, list(by_sig.items())))
    trip_cols = {f: _COLUMN_OF.get(f"trip.{f}", f"trip.{f}")
                 for f in ("v_peak", "a_peak", "stand_length", "t_start", "direction", "t_connection")}
    trip_fis = sorted({index.where[c] for c in trip_cols.values() if c in index.where})
    explicit_duration = _explicit(cfg, "sim.duration")
    groups: list[_Group] = []
    for combo in itertools.product(*[entries for _, _, entries in per_factor]):
        allowed: list = [None] * len(index.factors)
        colval: dict[str, Any] = {}
        for (fi, scols, _), (sig, digits) in zip(per_factor, combo):
            allowed[fi] = np.asarray(digits, dtype=np.int64)
            colval.update(zip(scols, sig))
        statics = {a.key: (colval[a.column].item() if hasattr(colval[a.column], "item") else colval[a.column])
                   for a in static_axes}
        p = set_params(base, statics, check=False)
        choice = [np.arange(index.factors[fi].n, dtype=np.int64) if allowed[fi] is None else allowed[fi]
                  for fi in trip_fis]
        mesh = dict(zip(trip_fis, (m.ravel() for m in np.meshgrid(*choice, indexing="ij")))) if choice else {}
        m = math.prod(len(c) for c in choice)

        def column(f: str):
            c = trip_cols[f]
            if c not in index.where:
                return None
            fi = index.where[c]
            return np.asarray(index.factors[fi].take(c, mesh[fi]), dtype=float)

        if p.trip.reference_file:        # a designed reference fixes the trip it replaces
            ref = _designed_reference(p, axes)
        else:
            trip_vals = {}
            for f in ("v_peak", "a_peak", "stand_length", "t_start", "direction"):
                v = column(f)
                trip_vals[f] = v if v is not None else np.full(m, float(getattr(p.trip, f)))
            ref = make_reference(dataclasses.replace(p.trip, **trip_vals))
        t_conn = column("t_connection")
        t_conn = t_conn if t_conn is not None else float(p.trip.t_connection)
        # end of the whole trip: n_stands stands, each followed by its connection in slips
        t_end = np.asarray(ref.t0) + np.asarray(trip_duration(ref, int(p.trip.n_stands), t_conn))
        t3 = float(np.max(t_end))
        dur = float(math.ceil(t3 + margin - 1e-9))
        if explicit_duration or "sim.duration" in statics:
            dur = max(dur, float(p.sim.duration))
        p = set_params(p, {"sim.duration": dur}, check=False)
        groups.append(_Group(statics=statics, params=p, duration=dur, index=index, allowed=allowed))
    return groups


def _designed_reference(p, axes: Sequence[_Axis]):
    """The reference of ``trip.reference_file`` (:func:`jaxtrip.config.trip_reference`); a sweep
    axis over a trip parameter the file replaces is refused (one line naming it)."""
    from ...config import trip_reference
    from ...config.reference_input import KEY, REPLACED

    for a in axes:
        if a.key in REPLACED and len(set(map(str, a.values))) > 1:
            raise ConfigError(a.key, list(a.values), f"cannot be swept with {KEY} set: the reference file "
                              f"fixes the trip it replaces ({', '.join(REPLACED)}); sweep several reference "
                              "files as separate configs")
    return trip_reference(p)


def _validate_cells(cfg: RunConfig, index: _Index, axes: Sequence[_Axis], groups: Sequence[_Group],
                    varied: Sequence[str]) -> None:
    """Validate every distinct parameter combination (seeds aside) of every group, in scenario
    order, so the first error names the first failing cell (``_context``): the config checks,
    the CFL limit once per (well, n_cells, dt), the reference feasibility of a moving trip."""
    from ...model import downhole
    from ...model.reference import check_reference

    cols = [c for c in index.columns if c != "seed"]
    seed_fi = len(index.factors) - 1
    for grp in groups:
        checked_well: set = set()
        seen: set = set()
        choice = [range(f.n) if a is None else a.tolist()
                  for fi, (f, a) in enumerate(zip(index.factors, grp.allowed)) if fi != seed_fi]
        for combo in itertools.product(*choice):
            row = {}
            for c in cols:
                fi = index.where.get(c)
                row[c] = index.const[c][0] if fi is None else index.factors[fi].arrays[c][combo[fi]]
            key = tuple(row[c] for c in cols)
            if key in seen:
                continue
            seen.add(key)
            ctx = _context(row, varied)
            vals = _row_values(row, axes)
            p = set_params(grp.params, vals, check=False)
            try:
                validate(cfg.replace(params=p, kind="trip"))
            except ConfigError as e:
                raise type(e)(e.key, e.value, e.message + ctx) from None
            wkey = (tuple(dataclasses.astuple(p.well)), p.sim.n_cells, p.sim.n_bha_cells, p.sim.n_bb_cells, p.sim.dt)
            if wkey not in checked_well:
                checked_well.add(wkey)
                try:
                    downhole.check_cfl(p.well, p.sim.n_cells, float(p.sim.dt), n_bha_cells=p.sim.n_bha_cells,
                                      n_bb_cells=p.sim.n_bb_cells)
                except ValueError as e:
                    raise ConfigError("sim.dt", p.sim.dt, str(e).split(": ", 1)[-1] + ctx) from None
            if float(p.trip.v_peak) > 0 and not p.trip.reference_file:   # a reference file: validate() checked it
                try:
                    check_reference(p.trip)
                except ValueError as e:
                    raise ConfigError("trip.v_peak", p.trip.v_peak, str(e) + ctx) from None


def _default_lanes(n_scenarios: int) -> int:
    """Lanes per compiled call: 256 on a GPU; on the CPU the smallest power of two at least a
    quarter of the largest group, within [8, 128] (128 lanes ran a 504-scenario sweep ~25 % faster
    than 16; small sweeps keep several calls to share out over the devices). It depends only
    on the sweep, not on the device count, so results stay bit-identical across devices."""
    try:
        import jax

        if jax.default_backend() != "cpu":
            return 256
    except RuntimeError:  # no backend can start here: size for the CPU
        pass
    quarter = max(1, math.ceil(n_scenarios / 4))
    return int(min(128, max(8, 2 ** math.ceil(math.log2(quarter)))))
