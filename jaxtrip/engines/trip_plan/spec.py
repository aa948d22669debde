"""The ``[plan]`` table: its spec for the config layer (:data:`TABLE`), the validated table
:class:`PlanSpec` and :func:`parse_plan` (every check before any compute; the scatter file is
read here)."""
from __future__ import annotations

import dataclasses
import math
from typing import Any

from ...config import EngineTable
from ..operability.bounds import n_needed
from ..operability.keys import CRITERIA
from ..operability.scatter import Scatter
from ..operability.spec import (baseline_mode, candidate_speeds, grid_axis, passed_sweep_options,
                               seeds_warnings, table_hindcast, table_scatter)
from ..operability.window import BAR, RHO_WATER
from ...model.well_schematic import parse_schematic
from ..sweep.spec import TABLE as SWEEP_TABLE
from .depths import DepthBin, bin_ends, depth_bins, depth_wells, shallowest_depth, stepped_depths, with_shoe
from .keys import _OPT, PLAN_KEYS, _err, _num

#: The ``[plan]`` table as the config layer sees it.
TABLE = EngineTable("plan", doc="trip schedule against bit depth of `jaxtrip plan`", takes_seeds=True,
                    runs_own_durations=True)


@dataclasses.dataclass(frozen=True)
class PlanSpec:
    """The validated ``[plan]`` table (see :data:`jaxtrip.engines.trip_plan.keys.PLAN_KEYS`)."""

    modes: tuple[str, ...]
    Hs: tuple[float, ...]          # m, ascending
    Tp: tuple[float, ...]          # s, ascending
    speeds: tuple[float, ...]      # m/s, slowest first
    seeds: tuple[int, ...]
    epsilon: float
    confidence: float
    criterion: str
    pore_emw_sg: float
    frac_emw_sg: float
    shoe_depth: float              # m along the hole; 0 = open hole from the surface (else cased above it)
    schematic: bool                # a well schematic (well.schematic): its own hydraulics, shoe = its last shoe
    casing_id_m: float             # m, the casing's inner diameter sqrt(4 well.A_c / pi) (0 without a casing)
    mpd_retune: bool               # MPD gains scaled per depth (any MPD mode listed and plan.mpd_retune)
    gains_depth: float             # m, the depth the base MPD gains are given for (well.L_d)
    td: float                      # m, total (measured) depth
    bins: tuple[DepthBin, ...]     # deepest first
    wells: tuple[dict, ...]        # per bin: well.L_d, well.L_bb, sim.n_cells, sim.n_bb_cells, sim.x_watch
    #                                (and well.shoe_depth with a casing)
    v_swab: float
    cell_length: float
    n_stands: int
    stand_length: float
    scatter: Scatter
    baseline: str
    sweep_options: dict
    n_needed: int
    warnings: tuple[str, ...]
    mpd: tuple = ()                # per bin: the MPD design (mpd_design.MPDDesign) with MPD modes, else ()
    mpd_mud_sg: float = 0.0        # the MPD design mud weight [sg] (0 without MPD modes)
    hindcast: Any = None           # the sea-state series for waiting on weather (plan.hindcast), or None
    hindcast_info: dict | None = None

    @property
    def depths(self) -> tuple[float, ...]:
        return tuple(b.depth for b in self.bins)

    @property
    def ends(self) -> tuple[tuple[float, ...], ...]:
        """Each bin's simulated ends (:func:`~.depths.bin_ends`)."""
        return bin_ends(self.bins)

    @property
    def fixed_params(self) -> dict[str, Any]:
        """The parameters every sweep of the plan sets besides its depth axes: with a casing
        (``shoe_depth`` > 0) ``well.casing = true`` and the deepest depth's ``well.shoe_depth``
        (each depth's own is an axis), the window's shoe in the hydraulics too; else none."""
        if not self.shoe_depth > 0 or self.schematic:
            return {}
        return {"well.casing": True, "well.shoe_depth": self.wells[0]["well.shoe_depth"]}

    @property
    def n(self) -> int:
        return len(self.seeds)

    @property
    def n_scenarios(self) -> int:
        return len(self.modes) * len(self.Hs) * len(self.Tp) * len(self.bins) * len(self.speeds) * self.n


def window_depth(depth: float, shoe_depth: float) -> float:
    """Where the window is taken for the bit at ``depth`` [m along the hole]: the shallowest
    open hole at or below the bit, ``max(depth, shoe_depth)``. Above the shoe the bit is in
    the casing and the formation it can swab or fracture is the open hole below the shoe,
    which sees the bit's pressure change carried down the column below the bit, with the
    column's own waves (the plan counts the shoe cell's extremes there, ``sim.x_watch``; the
    shoe's margin is the open hole's smallest); below the shoe, the bit (the largest swab: the
    whole string's annulus friction)."""
    return max(float(depth), float(shoe_depth))


def window_bar(spec_or_emw, depth: float, params, shoe_depth: float = 0.0, *, mpd: bool = False,
               td: float | None = None) -> tuple[float, float]:
    """(allowed drop, allowed rise) [bar] of the bit-cell pressure for the bit at ``depth`` (m
    along the hole): ``(p_static - p_atm) - pore g TVD`` and ``frac g TVD - (p_static - p_atm)``
    at the window depth's ``TVD = window_depth(depth, shoe_depth) cos(theta_d)``, the static
    gauge pressure there ``p_choke + rho_a g TVD`` (``spec_or_emw``: a :class:`PlanSpec`, whose
    ``shoe_depth`` and ``td`` then apply, or a (pore, frac) pair in sg).

    ``mpd``: an MPD mode's window, that of the MPD well's design at this depth (its mud, the
    scheduled back-pressure, the window over the open hole (shoe, window depth, TD):
    :mod:`.mpd_design`); it needs a :class:`PlanSpec` with MPD modes."""
    if mpd:
        if not isinstance(spec_or_emw, PlanSpec) or not spec_or_emw.mpd:
            raise ValueError("window_bar: an MPD mode's window needs the plan's MPD design (a PlanSpec with MPD modes)")
        des = next(m for m in spec_or_emw.mpd if math.isclose(m.depth_m, float(depth), abs_tol=1e-6))
        return des.dp_below_bar, des.dp_above_bar
    if isinstance(spec_or_emw, PlanSpec):
        pore, frac, shoe_depth = spec_or_emw.pore_emw_sg, spec_or_emw.frac_emw_sg, spec_or_emw.shoe_depth
    else:
        pore, frac = spec_or_emw
    w = params.well
    c = math.cos(float(w.theta_d))
    g, tvd = float(w.g), window_depth(depth, shoe_depth) * c
    gauge = float(w.p_choke) + float(w.rho_a) * g * tvd
    return (gauge - pore * RHO_WATER * g * tvd) / BAR, (frac * RHO_WATER * g * tvd - gauge) / BAR


def _mpd_designs(opt: dict, params, depths, shoe: float, td: float, pore: float, frac: float):
    """``(designs per depth, mud sg)`` of the MPD modes (:mod:`.mpd_design`); each bad value
    raises the one-line error of its key."""
    from .mpd_design import check_mud, mpd_design

    w, mp = params.well, params.mpd
    mud = float(w.rho_a) / RHO_WATER if opt["mpd_mud_sg"] is None else opt["mpd_mud_sg"]
    try:
        mud = check_mud(mud)
    except (TypeError, ValueError) as e:
        raise _err("mpd_mud_sg", opt["mpd_mud_sg"], str(e) if isinstance(e, ValueError) else "must be a number [sg]")
    how = _OPT.choice("mpd_setpoint", opt["mpd_setpoint"], ("schedule", "fixed"))
    c = math.cos(float(w.theta_d))
    cap = float(mp.sp_cap) * float(mp.p_rcd_max)
    out = []
    for d in depths:
        try:
            out.append(mpd_design(pore_sg=pore, frac_sg=frac, mud_sg=mud, depth=d, z_window=window_depth(d, shoe) * c,
                                  z_td=td * c, z_shoe=shoe * c, p_choke=float(w.p_choke), g=float(w.g), p_cap=cap,
                                  p_fixed=float(mp.p_sp) if how == "fixed" else None))
        except ValueError as e:
            key = "mpd_setpoint" if how == "fixed" and "outside" in str(e) else "mpd_mud_sg"
            raise _err(key, opt[key] if opt[key] is not None else mud, str(e)) from None
    return tuple(out), mud


def _modes(v: Any, params) -> tuple[str, ...]:
    from ...model.params import MODES, mode_mpd

    modes = v if isinstance(v, (list, tuple)) else [v]
    if not modes:
        raise _err("modes", v, "empty list: give at least one mode")
    for m in modes:
        if not isinstance(m, str) or m not in MODES:
            raise _err("modes", m, "unknown mode; expected one of " + ", ".join(MODES))
        if mode_mpd(m) and not params.mpd.rcd:
            raise _err("modes", m, "an MPD mode needs the MPD hardware: set mpd.rcd = true in the base config")
    if len(set(modes)) != len(modes):
        raise _err("modes", v, "a mode is listed twice")
    return tuple(modes)


def _speeds(v: Any, params) -> tuple[float, ...]:
    return candidate_speeds(v, params, _OPT)


def _depths(opt: dict, params, td: float, cell_length: float) -> tuple[float, ...]:
    w = params.well
    l_bha = _lower_length(params)
    low = shallowest_depth(l_bha, cell_length)
    if opt["depths"] is not None:
        ds = list(_OPT.nums("depths", opt["depths"]))
        if not ds:
            raise _err("depths", opt["depths"], "empty list: give at least one bit depth")
        for d in ds:
            if not 0.0 <= d <= td:
                raise _err("depths", d, f"outside the well [0, plan.td = {td:g} m]")
            if d >= td:
                raise _err("depths", d, f"at the well bottom plan.td = {td:g} m: the bit needs a below-bit volume")
            if d < low:
                raise _err("depths", d, f"shallower than the BHA (well.L_bha = {l_bha:g} m) plus two pipe cells of "
                           f"plan.cell_length = {cell_length:g} m ({low:g} m): the string grid needs them")
        if len(set(ds)) != len(ds):
            raise _err("depths", opt["depths"], "depths must be distinct")
        return tuple(sorted(ds, reverse=True))
    step = _num("depth_step", opt["depth_step"])
    if not step > 0:
        raise _err("depth_step", opt["depth_step"], "must be > 0 m (the length of a depth bin)")
    d0 = float(w.L_d)
    if d0 < low:
        raise _err("depth_step", step, f"the base bit depth well.L_d = {d0:g} m is shallower than the BHA plus two "
                   f"pipe cells ({low:g} m): nothing to plan")
    return stepped_depths(d0, step, low)


def _lower_length(params) -> float:
    """The string below the drill pipe, m: the BHA, with a schematic also the heavy-weight pipe
    (the shallowest plan depth keeps all of it in the hole)."""
    sch = parse_schematic(params.well.schematic)
    return max(float(params.well.L_bha), sch.lower_length if sch is not None else 0.0)


def _shoe(opt: dict, params, td: float) -> float:
    """``plan.shoe_depth``: given, or the base config's casing shoe (0 without a casing; a
    schematic's last shoe); with a base casing or schematic it must be that shoe (one geometry
    for the window and the hydraulics)."""
    w = params.well
    sch = parse_schematic(w.schematic)
    if sch is not None:
        if opt["shoe_depth"] is not None and not math.isclose(_num("shoe_depth", opt["shoe_depth"]), sch.shoe,
                                                             rel_tol=0.0, abs_tol=1e-6):
            raise _err("shoe_depth", opt["shoe_depth"], f"differs from the well schematic's last shoe ({sch.shoe:g} m): "
                       "the window and the hydraulics take one shoe (leave plan.shoe_depth out)")
        if not sch.shoe < td:
            raise _err("shoe_depth", sch.shoe, f"the schematic's last shoe must lie above plan.td = {td:g} m")
        return sch.shoe
    if opt["shoe_depth"] is None:
        shoe = float(w.shoe_depth) if w.casing else 0.0
        if w.casing and not shoe < td:
            raise _err("shoe_depth", shoe, f"the base config's well.shoe_depth must lie above plan.td = {td:g} m")
        return shoe
    shoe = _num("shoe_depth", opt["shoe_depth"])
    if not 0.0 <= shoe < td:
        raise _err("shoe_depth", opt["shoe_depth"], f"must lie within [0, plan.td = {td:g} m) (0: open hole from the "
                   "surface)")
    if w.casing and not math.isclose(shoe, float(w.shoe_depth), rel_tol=0.0, abs_tol=1e-6):
        raise _err("shoe_depth", opt["shoe_depth"], f"differs from the base config's casing shoe well.shoe_depth = "
                   f"{float(w.shoe_depth):g} m: the window and the hydraulics take one shoe (leave "
                   "plan.shoe_depth out)")
    return shoe


def _casing_id(params, schematic, shoe: float) -> float:
    """The ID of the string the last shoe ends (0 without a shoe), m."""
    if not shoe > 0:
        return 0.0
    if schematic is not None:
        return math.sqrt(4.0 * next(a for x, a in schematic.wall if x >= shoe - 1e-6) / math.pi)
    return math.sqrt(4.0 * float(params.well.A_c) / math.pi)


def _window(opt: dict, params, depths, shoe: float, td: float, modes) -> tuple[float, float]:
    for k, other in (("pore_emw_sg", "frac_emw_sg"), ("frac_emw_sg", "pore_emw_sg")):
        if opt[k] is None:
            raise _err(k, None, "missing: a trip plan's window is given as pore and fracture equivalent mud "
                       "weights [sg] (plan.pore_emw_sg and plan.frac_emw_sg)")
    pore = _num("pore_emw_sg", opt["pore_emw_sg"], positive=True)
    frac = _num("frac_emw_sg", opt["frac_emw_sg"], positive=True)
    if pore >= frac:
        raise _err("frac_emw_sg", opt["frac_emw_sg"], f"the fracture EMW must exceed the pore EMW plan.pore_emw_sg "
                   f"= {pore:g} sg (lower bound above the upper)")
    from ...model.params import mode_mpd

    if not any(not mode_mpd(m) for m in modes):
        return pore, frac        # MPD modes alone: their own design's window (_mpd_designs)
    for d in depths:
        lo, hi = window_bar((pore, frac), d, params, shoe)
        if not lo > 0:
            raise _err("pore_emw_sg", pore, f"must be below the mud's static equivalent density at the bit "
                       f"depth {d:g} m (well.rho_a = {float(params.well.rho_a):g} kg/m^3): the static well "
                       "would be underbalanced")
        if not hi > 0:
            raise _err("frac_emw_sg", frac, f"must be above the mud's static equivalent density at the bit depth "
                       f"{d:g} m: the static well would fracture the formation")
    return pore, frac


def _check_cells(params, wells, depths, cell_length: float) -> None:
    """Every depth's grid against the CFL limit of ``sim.dt``, the error naming plan.cell_length."""
    from ...config import set_params
    from ...model import downhole

    for d, wd in zip(depths, wells):
        p = set_params(params, dict(wd, **({"well.casing": True} if "well.shoe_depth" in wd else {})), check=False)
        try:
            downhole.check_cfl(p.well, p.sim.n_cells, float(p.sim.dt), n_bha_cells=p.sim.n_bha_cells,
                               n_bb_cells=p.sim.n_bb_cells)
        except ValueError as e:
            raise _err("cell_length", cell_length, f"too short for sim.dt at the bit depth {d:g} m: "
                       + str(e).split(": ", 1)[-1]) from None


def parse_plan(cfg) -> PlanSpec:
    """Validate the raw [plan] table of ``cfg`` against ``cfg``, before any compute; raises
    ``ConfigError`` naming the key."""
    from ...config import ConfigError, seed_list

    if cfg.table(TABLE.name) is None:
        raise ConfigError(TABLE.name, None, "a trip-plan config needs a [plan] table (modes, Hs, Tp, speeds, seeds, "
                          "pore_emw_sg, frac_emw_sg, ...): see `jaxtrip plan --help`")
    for other in (SWEEP_TABLE.name, "operability"):
        if cfg.table(other) is not None:
            raise ConfigError(other, cfg.table(other), f"a trip-plan config takes its axes from [plan]; remove [{other}]")
    _OPT.need_trip(cfg, "jaxtrip plan", reference_use="simulate and sweep")
    opt = _OPT.read(cfg, PLAN_KEYS)
    p = cfg.params
    modes = _modes(opt["modes"], p)
    Hs, Tp = grid_axis(_OPT, "Hs", opt["Hs"], "waves.Hs"), grid_axis(_OPT, "Tp", opt["Tp"], "waves.Tp")
    speeds = _speeds(opt["speeds"], p)
    seeds = seed_list("plan.seeds", opt["seeds"], int(cfg.seed))
    epsilon = _num("epsilon", opt["epsilon"])
    if not 0.0 < epsilon < 1.0:
        raise _err("epsilon", opt["epsilon"], "must lie strictly between 0 and 1 (a probability per trip)")
    confidence = _num("confidence", opt["confidence"])
    if not 0.0 < confidence < 1.0:
        raise _err("confidence", opt["confidence"], "must lie strictly between 0 and 1 (e.g. 0.95)")
    criterion = _OPT.choice("criterion", opt["criterion"], CRITERIA)
    cell_length = _num("cell_length", opt["cell_length"])
    if not cell_length > 0:
        raise _err("cell_length", opt["cell_length"], "must be > 0 m")
    td_default = float(p.well.L_d) + float(p.well.L_bb)
    td = td_default if opt["td"] is None else _num("td", opt["td"])
    if not td > float(p.well.L_bha):
        raise _err("td", opt["td"], f"must be deeper than the BHA, well.L_bha = {float(p.well.L_bha):g} m")
    if opt["depths"] is None and not td > float(p.well.L_d):
        raise _err("td", td, f"must be deeper than the base bit depth well.L_d = {float(p.well.L_d):g} m")
    shoe = _shoe(opt, p, td)
    # the shoe a bin end: the smallest margin of the bin holding it (depths.with_shoe)
    depths = with_shoe(_depths(opt, p, td, cell_length), shoe, shallowest_depth(_lower_length(p), cell_length))
    pore, frac = _window(opt, p, depths, shoe, td, modes)
    from ...model.params import mode_mpd

    has_mpd = any(mode_mpd(m) for m in modes)
    designs, mud_mpd = _mpd_designs(opt, p, depths, shoe, td, pore, frac) if has_mpd else ((), 0.0)
    # the below-bit cells' CFL length at sim.dt (check_cfl's Courant limit 0.9)
    min_bb_cell = math.sqrt(float(p.well.beta_bb) / float(p.well.rho_bb)) * float(p.sim.dt) / 0.9
    schematic = parse_schematic(p.well.schematic)
    wells = depth_wells(depths, td, float(p.well.L_bha), int(p.sim.n_bha_cells), cell_length, min_bb_cell,
                        shoe_depth=0.0 if schematic is not None else shoe)   # a schematic holds its own casings
    # the shoe watched in the hole below the bit while the bit is above it (else the bit cell)
    wells = tuple(dict(w, **{"sim.x_watch": shoe if shoe > d else 0.0}) for w, d in zip(wells, depths))
    _check_cells(p, wells, depths, cell_length)
    v_swab = _num("v_swab", opt["v_swab"])
    if not v_swab > 0:
        raise _err("v_swab", opt["v_swab"], "must be > 0 m/s")
    _speeds([v_swab], p)   # fits the stand
    scatter = table_scatter(opt, cfg, _OPT)[1]
    retune = _OPT.flag("mpd_retune", opt["mpd_retune"]) and any(mode_mpd(m) for m in modes)
    gains_depth = float(p.well.L_d)
    if retune and not any(math.isclose(d, gains_depth, abs_tol=1e-6) for d in depths):
        raise _err("depths", opt["depths"], f"must include the MPD gains' bit depth well.L_d = {gains_depth:g} m "
                   "(the gains are scaled from there), or set plan.mpd_retune = false")
    baseline = baseline_mode(opt, modes, _OPT)
    sweep_options = passed_sweep_options(opt, _OPT)
    nn = n_needed(epsilon, confidence)
    warns = seeds_warnings(_OPT, len(seeds), criterion, epsilon, confidence)
    if not has_mpd and (opt["mpd_mud_sg"] is not None or opt["mpd_setpoint"] != "schedule"):
        warns.append("plan.mpd_mud_sg / plan.mpd_setpoint apply to MPD modes only: no MPD mode is listed")
    under = [d.depth_m for d in designs if not d.overbalanced_without_bp]
    if under:
        warns.append(f"the MPD mud ({mud_mpd:g} sg) is underbalanced without its back-pressure at the bit depths "
                     + ", ".join(f"{d:g}" for d in under) + " m: the well would flow if the back-pressure were lost")
    if not p.trip.remove_stands and int(p.trip.n_stands) > 1:
        warns.append("trip.remove_stands = false: the stands pulled in a realisation stay on the hook")
    return PlanSpec(modes=modes, Hs=Hs, Tp=Tp, speeds=speeds, seeds=seeds, epsilon=epsilon, confidence=confidence,
                    criterion=criterion, pore_emw_sg=pore, frac_emw_sg=frac, shoe_depth=shoe,
                    schematic=schematic is not None, casing_id_m=_casing_id(p, schematic, shoe),
                    mpd_retune=retune, gains_depth=gains_depth, td=td,
                    bins=depth_bins(depths, float(p.trip.stand_length)), wells=wells, v_swab=v_swab,
                    cell_length=cell_length, n_stands=int(p.trip.n_stands),
                    stand_length=float(p.trip.stand_length), scatter=scatter, baseline=baseline,
                    sweep_options=sweep_options, n_needed=nn, warnings=tuple(warns), mpd=designs, mpd_mud_sg=mud_mpd,
                    **dict(zip(("hindcast", "hindcast_info"), table_hindcast(opt, cfg, _OPT, scatter))))
