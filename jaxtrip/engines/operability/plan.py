"""The sweeps of an operability run, one per candidate speed: their configs, their validated
plans (:func:`plan_operability`, nothing compiled) and the plan's description."""
from __future__ import annotations

from typing import Any

from ..sweep.spec import TABLE as SWEEP_TABLE
from .spec import TABLE, OperabilitySpec, parse_operability, speed_tag


def _sweep_config(cfg, spec: OperabilitySpec, v: float):
    from ...config import set_params

    table: dict[str, Any] = {"mode": list(spec.modes), "Hs": list(spec.Hs), "Tp": list(spec.Tp),
                             "seeds": list(spec.seeds), "tables": [], "figures": [], **spec.sweep_options}
    sub = cfg.with_table(TABLE, None).with_table(SWEEP_TABLE, table)
    return sub.replace(params=set_params(cfg.params, {"trip.v_peak": float(v)}), name=f"{cfg.name}_v_{speed_tag(v)}")


def plan_operability(cfg, spec: OperabilitySpec | None = None) -> list[tuple[float, Any, Any]]:
    """``[(speed, sweep RunConfig, SweepPlan)]``, one per candidate speed, every scenario
    validated (:func:`jaxtrip.engines.sweep.plan_sweep`: parameters, CFL, reference), nothing compiled.
    A sweep-level error names the speed."""
    from ...config import ConfigError
    from ..sweep import plan_sweep

    spec = spec or parse_operability(cfg)
    out = []
    for v in spec.speeds:
        sub = _sweep_config(cfg, spec, v)
        try:
            plan = plan_sweep(sub)
        except ConfigError as e:
            raise type(e)(e.key, e.value, e.message + f" (operability.speeds: v_peak = {v:g} m/s)") from None
        out.append((v, sub, plan))
    return out


def describe_plan(plans, spec: OperabilitySpec) -> str:
    lines = [f"operability: {len(spec.modes)} mode(s) x {len(spec.Hs)} Hs x {len(spec.Tp)} Tp x "
             f"{len(spec.speeds)} speeds x {spec.n} seeds = {spec.n_scenarios} trips of {spec.n_stands} stand(s)"
             + (f" with {spec.t_connection:g} s connections" if spec.t_connection else "")]
    for v, _, plan in plans:
        durs = sorted({g.duration for g in plan.groups})
        lines.append(f"  v_peak = {v:g} m/s: {plan.n_scenarios} scenarios, {', '.join(f'{d:g}' for d in durs)} s "
                     f"simulated, {len(plan.chunks)} chunk(s) of <= {plan.chunk_size}, lanes {plan.lanes}")
    return "\n".join(lines)
