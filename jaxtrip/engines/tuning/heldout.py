"""Held-out evaluation: every design on fresh seeds (disjoint from the training seeds,
asserted), the real delta p over each design's own and the common window, rms persistence,
trip time, saturation, one row per run."""
from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from ...report.flags import status_and_flags
from .labels import BAR, _col
from .objective import _keys, scenario_batch


def check_disjoint(train_seeds: Sequence[int], heldout_seeds: Sequence[int]) -> None:
    """Raise ``AssertionError`` unless the held-out seeds are disjoint from the training seeds."""
    common = sorted(set(int(s) for s in train_seeds) & set(int(s) for s in heldout_seeds))
    if common:
        raise AssertionError(f"held-out seeds overlap the training seeds: {common[:10]}")


def evaluate(base, names: Sequence[str], designs: Mapping[str, Callable[[float], Sequence[float]]], *,
             seeds: Sequence[int], Hs: Sequence[float], Tp: Sequence[float], train_seeds: Sequence[int],
             twin: bool = True, chunk: int = 32, soft_tau: float = 1e4, stream=None):
    """Run every design (label -> Hs -> parameter values) on every (Hs, Tp, seed) and return a
    pandas DataFrame, one row per run: the real delta p ``dp_bh_bar`` (8.3) over the design's
    own window, ``dp_common_bar`` over the common window [max t1 of all designs, t2], the rms
    persistence (8.4, with ``twin``), trip time, saturation, peak power, soft_dp, p_win_std,
    ``slips_swing_bar`` (the in-slips range of the bottom-hole pressure; NaN without a
    connection), and with the MPD topside on (``base`` in an MPD mode) its outcome:
    ``choke_p_max_bar`` / ``choke_p_min_bar`` (gauge), ``rcd_margin_bar`` (``mpd.p_rcd_max`` less
    the choke's peak), ``relief_open_s`` and ``choke_limit_s``; every row has the sweep's
    ``status`` and ``flags`` (:func:`jaxtrip.report.flags.status_and_flags`: a relief-valve lift,
    the choke's range exhausted or the manifold below atmospheric is never ``ok``).

    The held-out seeds must be disjoint from ``train_seeds`` (asserted). One compiled function
    for all designs (the parameters are inputs); batches of ``chunk`` (the last one padded).
    """
    import jax
    import jax.numpy as jnp
    import pandas as pd

    from ...config import set_params
    from ...model.reference import make_reference
    from ...model.trip import simulate_trip

    check_disjoint(train_seeds, seeds)
    assert not set(map(int, seeds)) & set(map(int, train_seeds)), "held-out seeds overlap training seeds"
    names = tuple(names)
    sc = scenario_batch(seeds, Hs, Tp)
    rows, vals = [], []
    for label, fn in designs.items():
        for h, t, s in zip(sc["Hs"], sc["Tp"], sc["seed"]):
            rows.append({"design": label, "Hs_m": float(h), "Tp_s": float(t), "seed": int(s)})
            vals.append([float(v) for v in fn(float(h))])
    vals = np.asarray(vals, np.float64)
    # common window start: the latest t1 among the designs (per Hs row set, all the same t2)
    t1 = np.empty(len(rows))
    for i, v in enumerate(vals):
        q = set_params(base, dict(zip(names, v)), check=False)
        t1[i] = float(make_reference(q.trip).t1)
    key_of = lambda r: (r["Hs_m"], r["Tp_s"], r["seed"])  # noqa: E731
    t1c: dict[tuple, float] = {}
    for r, t in zip(rows, t1):
        t1c[key_of(r)] = max(t1c.get(key_of(r), -np.inf), t)
    t1_common = np.array([t1c[key_of(r)] for r in rows])

    dtype = jnp.float64 if base.sim.dtype == "float64" else jnp.float32

    @jax.jit
    def run(values, keys, h, tp, t1c_):
        def one(v, k, hh, tt, tc):
            upd = {n: v[i] for i, n in enumerate(names)}
            upd["waves.Hs"], upd["waves.Tp"] = hh, tt
            q = set_params(base, upd, check=False)
            m, tr = simulate_trip(q, k, twin=twin, soft_tau=soft_tau, record_every=1)
            t, p = tr["t_s"], tr["p_bh_bar"]
            win = (t >= tc) & (t <= m["t2"])
            m = dict(m)
            m["dp_common"] = (jnp.max(jnp.where(win, p, -jnp.inf)) - jnp.min(jnp.where(win, p, jnp.inf))) * BAR
            return m
        return jax.vmap(one)(values, keys, h, tp, t1c_)

    n = len(rows)
    outs: dict[str, list] = {}
    seeds_all = np.array([r["seed"] for r in rows])
    t0 = time.perf_counter()
    for start in range(0, n, chunk):
        idx = np.arange(start, min(start + chunk, n))
        pad = np.concatenate([idx, np.full(chunk - len(idx), idx[-1])]) if len(idx) < chunk else idx
        m = run(jnp.asarray(vals[pad], dtype), _keys(seeds_all[pad]),
                jnp.asarray([rows[i]["Hs_m"] for i in pad], dtype), jnp.asarray([rows[i]["Tp_s"] for i in pad], dtype),
                jnp.asarray(t1_common[pad], dtype))
        for k, v in m.items():
            outs.setdefault(k, []).append(np.asarray(v, np.float64)[: len(idx)])
        if stream is not None:
            stream.write(f"tune[heldout]: {idx[-1] + 1}/{n} runs ({time.perf_counter() - t0:.1f} s)\n")
            stream.flush()
    m = {k: np.concatenate(v) for k, v in outs.items()}
    df = pd.DataFrame(rows)
    for i, nme in enumerate(names):
        df[_col(nme)] = vals[:, i]
    df["dp_bh_bar"] = m["dp_bh"] / BAR
    df["dp_common_bar"] = m["dp_common"] / BAR
    df["rms_persist_bar"] = m["rms_persist"] / BAR if twin else np.nan
    df["soft_dp_bar"] = m["soft_dp"] / BAR
    df["p_win_std_bar"] = m["p_win_std"] / BAR
    df["trip_time_s"] = m["trip_time"]
    df["t1_s"], df["t2_s"], df["t1_common_s"] = m["t1"], m["t2"], t1_common
    df["sat_excess_rms"] = m["sat_excess_rms"]
    df["saturated_frac"] = m["saturated_frac"]
    df["peak_power_kW"] = m["peak_power"] / 1e3
    df["slips_swing_bar"] = (m["p_slips_max_rel"] - m["p_slips_min_rel"]) / BAR
    mpd_on = float(base.mpd.on) > 0.5
    mpd = None
    if mpd_on:
        p_rcd = float(base.mpd.p_rcd_max)
        df["choke_p_max_bar"], df["choke_p_min_bar"] = m["choke_p_max"] / BAR, m["choke_p_min"] / BAR
        df["rcd_margin_bar"] = (p_rcd - m["choke_p_max"]) / BAR
        df["relief_open_s"], df["choke_limit_s"] = m["relief_open_s"], m["choke_limit_s"]
        mpd = {k: m[k] for k in ("relief_open_s", "choke_limit_s", "choke_p_max", "choke_p_min")}
        mpd["p_rcd_max"] = p_rcd
    df["diverged"] = m["diverged"].astype(bool)
    df["status"], df["flags"] = status_and_flags(
        diverged=df["diverged"].to_numpy(), window_complete=m["window_complete"].astype(bool), p_abs_min=m["p_abs_min"],
        p_vap=float(base.well.p_vap), saturated_frac=m["saturated_frac"], travel_frac=m.get("travel_frac_min"), mpd=mpd)
    metric_cols = [c for c in df.columns if c.endswith(("_bar", "_kW", "_open_s", "_limit_s"))
                   or c in ("sat_excess_rms", "saturated_frac")]
    df.loc[df["diverged"], metric_cols] = np.nan
    return df
