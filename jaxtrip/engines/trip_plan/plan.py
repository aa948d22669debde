"""The sweeps of a trip plan: the calm-sea sweep of the steady swab at ``plan.v_swab``, one
sweep per candidate speed over mode x Hs x Tp x bit depth x seeds, and with MPD modes their
own calm sweep; their configs, their validated plans (:func:`plan_trip`, nothing compiled)
and the plan's description."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ...model.params import mode_mpd
from ..operability.spec import speed_tag
from ..sweep.spec import TABLE as SWEEP_TABLE
from .mpd_gains import GAINS, depth_gains
from .spec import TABLE, PlanSpec, parse_plan

#: The depth axes of every sweep of a plan, varied together (one value per bit depth); with a
#: casing also ``well.shoe_depth`` (:data:`CASED_AXES`: each depth's shoe, capped at its BHA top).
DEPTH_AXES = ("well.L_d", "well.L_bb", "sim.n_cells", "sim.n_bb_cells", "sim.x_watch")
CASED_AXES = DEPTH_AXES + ("well.shoe_depth",)
#: The run folder of the calm-sea sweep of the non-MPD modes under ``DIR/runs/`` (run first:
#: its steady swab scales the MPD gains), and of the MPD modes' calm sweep.
CALM, CALM_MPD = "calm", "calm_mpd"


def calm_modes(spec: PlanSpec) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(modes of the ``calm`` sweep, modes of the ``calm_mpd`` sweep): the non-MPD modes (or
    ``constant`` alone, to identify the swab, when every listed mode is an MPD one) and the
    MPD modes."""
    plain = tuple(m for m in spec.modes if not mode_mpd(m))
    return plain or ("constant",), tuple(m for m in spec.modes if mode_mpd(m))


def _sweep_table(spec: PlanSpec, gains, *, modes, Hs, Tp, seeds, **extra) -> dict[str, Any]:
    table: dict[str, Any] = {"mode": list(modes), "Hs": list(Hs), "Tp": list(Tp), "seeds": list(seeds),
                             "tables": [], "figures": [], **spec.sweep_options, **extra}
    axes = list(CASED_AXES if spec.shoe_depth > 0 and not spec.schematic else DEPTH_AXES)
    for k in tuple(axes):
        table[k] = [w[k] for w in spec.wells]
    if spec.mpd:      # the MPD modes' back-pressure setpoint per depth (mpd_design; no effect with mpd.on = 0)
        axes.append("mpd.p_sp")
        table["mpd.p_sp"] = [d.p_sp for d in spec.mpd]
    if gains is not None:
        axes += list(GAINS)
        for k in GAINS:
            table[k] = [g[k] for g in gains]
    if len(spec.wells) > 1:
        table["zip"] = [axes]
    return table


def _sub(cfg, spec: PlanSpec, table: dict, v: float, name: str, t_record: float | None = None):
    """The sweep config: ``table`` as its [sweep], ``trip.v_peak = v``, the recorded time and
    the plan's fixed parameters (:attr:`PlanSpec.fixed_params`: the casing of the window's shoe)."""
    from ...config import set_params

    sub = cfg.with_table(TABLE, None).with_table(SWEEP_TABLE, table)
    values = ({"trip.v_peak": float(v)} | spec.fixed_params
              | ({} if t_record is None else {"sim.t_record": float(t_record)}))
    return sub.replace(params=set_params(cfg.params, values), name=name)


def plan_trip(cfg, spec: PlanSpec | None = None,
              swab: Mapping[float, float] | None = None) -> list[tuple[str, float, Any, Any]]:
    """``[(run folder, speed, sweep RunConfig, SweepPlan)]`` in run order, every scenario
    validated (:func:`jaxtrip.engines.sweep.plan_sweep`), nothing compiled; an error names the
    sweep. Every sweep has the plan's one geometry: each depth's remaining string and, with a
    casing shoe, the casing above it (``well.casing`` on, ``well.shoe_depth`` a depth axis):

    * ``calm``: Hs = 0, one seed, at ``plan.v_swab``, the non-MPD modes (:func:`calm_modes`),
      with the window's mean deviation: the steady swab per depth;
    * ``v_<speed>``: one per candidate speed over every mode;
    * ``calm_mpd`` (with MPD modes): the MPD modes' steady swab.

    With MPD modes and ``plan.mpd_retune`` the sweeps after ``calm`` carry the MPD gains per
    depth (:mod:`.mpd_gains`), scaled by ``swab`` (``{bit depth: calm steady swab [bar]}``, the
    ``calm`` sweep's result); without it (before the calm sweep, or a dry run) they carry the
    base gains and are re-planned once it is known.

    One compiled program per depth group serves every sweep: each sweep simulates the longest
    speed's duration (``sim.duration``, static) and records its own trip, to its own end plus
    the margin (``sim.t_record``, traced), so a faster speed's metrics are those of its own,
    shorter run while the programs are compiled once (and read back from the persistent cache
    when evicted)."""
    from ...config import ConfigError
    from ..sweep import plan_sweep

    spec = spec or parse_plan(cfg)
    gains = depth_gains(spec, cfg.params, swab) if spec.mpd_retune else None
    plain, mpd = calm_modes(spec)
    calm = dict(Hs=[0.0], Tp=spec.Tp[:1], seeds=spec.seeds[:1], window_mean=True)
    jobs = [(CALM, spec.v_swab, _sweep_table(spec, None, modes=plain, **calm))]
    jobs += [(f"v_{speed_tag(v)}", v, _sweep_table(spec, gains, modes=spec.modes, Hs=spec.Hs, Tp=spec.Tp,
                                                     seeds=spec.seeds)) for v in spec.speeds]
    if mpd:
        jobs.append((CALM_MPD, spec.v_swab, _sweep_table(spec, gains, modes=mpd, **calm)))

    def planned(tag, v, table, t_record=None):
        sub = _sub(cfg, spec, table, v, f"{cfg.name}_{tag}", t_record)
        try:
            return sub, plan_sweep(sub)
        except ConfigError as e:
            raise type(e)(e.key, e.value, e.message + f" (plan: the {tag} sweep, v_peak = {v:g} m/s)") from None

    # each speed's own duration (the whole trip plus the margin), then the longest for all
    first = [planned(tag, v, table)[1] for tag, v, table in jobs]
    own = [max(g.duration for g in plan.groups) for plan in first]
    duration = max(own)
    out = []
    for (tag, v, table), t_rec in zip(jobs, own):
        table = dict(table, **{"sim.duration": [duration]})
        if tag in (CALM, CALM_MPD) and "lanes" not in table:
            table["lanes"] = first[1].lanes    # the speeds' lanes: their programs, compiled once
        out.append((tag, v, *planned(tag, v, table, t_rec)))
    return out


def describe_plan(plans, spec: PlanSpec) -> str:
    lines = [f"plan: {len(spec.modes)} mode(s) x {len(spec.Hs)} Hs x {len(spec.Tp)} Tp x {len(spec.bins)} bit depths "
             f"x {len(spec.speeds)} speeds x {spec.n} seeds = {spec.n_scenarios} trips of {spec.n_stands} stand(s), "
             f"TD {spec.td:g} m; bit depths " + ", ".join(f"{d:g}" for d in spec.depths) + " m",
             f"  bins: each from its depth up to the next, passing a speed only where both its ends do (the "
             f"last, above {spec.depths[-1]:g} m, at its depth alone); "
             + (f"the well schematic at every depth (riser, casings; open hole below the shoe at {spec.shoe_depth:g} "
                "m, the window's shoe)" if spec.schematic else
                f"cased to the shoe at {spec.shoe_depth:g} m (well.A_c) at every depth, the window's shoe"
                if spec.shoe_depth > 0 else "open hole from the surface")]
    for tag, v, _, plan in plans:
        durs = sorted({g.duration for g in plan.groups})
        lines.append(f"  {tag} (v_peak = {v:g} m/s): {plan.n_scenarios} scenarios in {len(plan.groups)} compiled "
                     f"group(s), {', '.join(f'{d:g}' for d in durs)} s simulated (recorded to "
                     f"{float(plan.cfg.params.sim.t_record):g} s), {len(plan.chunks)} chunk(s)")
    if spec.mpd:
        lines.append(f"  MPD well: mud {spec.mpd_mud_sg:g} sg; back-pressure setpoint [bar] per bit depth (window "
                     "drop / rise [bar]; pore margin without the back-pressure [bar]): "
                     + ", ".join(f"{d.depth_m:g} m {d.p_sp / 1e5:.3g} ({d.dp_below_bar:.3g} / {d.dp_above_bar:.3g}; "
                                 f"{d.margin_no_bp_bar:.3g})" for d in spec.mpd))
    if spec.mpd_retune:
        lines.append(f"  MPD gains {', '.join(GAINS)} per depth: scaled from {spec.gains_depth:g} m by the calm "
                     "sweep's steady swab (known once it has run)")
    return "\n".join(lines)
