"""Online metrics of a trip run (ch. 8): accumulated step by step inside the scan, so a run
keeps no pressure series unless a trace is asked for, and finished once at the end.

The window is the constant-reference phase [t1, t2] of the first stand (8.3); the smooth
statistics (a log-sum-exp soft range, the window's standard deviation, the saturation excess)
are the tuner's differentiable objectives.

Differentiable and not. The extremes (``dp_bh``, ``p_min_rel``, ``p_max_rel``, the in-slips
extremes, ``peak_power``, ``p_abs_min``) are maxima and minima of a hard window: their
gradient is that of the extreme sample (a subgradient; it jumps where the extreme moves to
another sample) and it ignores the window's edges; so does ``dp_detrended``
(:func:`detrended_range`). Counts and flags (``saturated_frac``,
``diverged``, ``window_complete``) have no gradient. The soft statistics weight each sample by
the smooth window of :func:`soft_window` (sigmoid edges of width ``soft_edge``, 10 ms by
default), so a window edge that moves with a_peak or v_peak changes the weights smoothly and
the gradient sees it: ``soft_dp``, ``p_win_std``, ``soft_rms_persist`` (with the twin) and
``soft_slips_swing`` (in slips: differentiable in the controller's, the heave filter's and
the MPD's parameters; the slips are set at whole plant steps, so nothing after the first
connection is differentiable in a_peak or v_peak).
"""
from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["sqrt0", "soft_window", "metrics_init", "accumulate", "track_stands", "stand_progress", "finish_metrics",
           "hold_metrics", "detrended_range", "TRAVEL_TOL", "MIN_TRAVEL_FRAC"]

#: A stand is reached when the hoisted distance is at least (1 - TRAVEL_TOL) of the plan.
TRAVEL_TOL = 0.01
#: Floor of the achieved fraction in the extrapolated stand time (a stand stuck at 0 m reads
#: 100 x its planned time, a finite number; its status says it was not reached).
MIN_TRAVEL_FRAC = 0.01
#: Samples further than this many edge widths outside the soft window are left out (weight <
#: e^-30 of the window's).
EDGE_SPAN = 30.0


def sqrt0(x):
    """sqrt(max(x, 0)): exactly 0 at 0 (no 1e-15 floor), with a finite zero gradient there."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def soft_window(t, t1, t2, edge: float):
    """The smooth window over [t1, t2]: ``(log_w, near)``, the log of the weight
    ``w = sigmoid((t - t1) / edge) sigmoid((t2 - t) / edge)`` and the mask of the samples it
    keeps (within ``EDGE_SPAN`` edge widths of the window). ``edge`` (s, static) 0 gives the
    hard window (weight 1 inside, nothing outside). With edge >= dt the weights of samples
    dt apart sum to a smooth function of t1 and t2 (ripple ~ exp(-2 pi^2 edge / dt))."""
    if edge <= 0:
        return jnp.zeros_like(t), (t >= t1) & (t <= t2)
    a, b = (t - t1) / edge, (t2 - t) / edge
    return jax.nn.log_sigmoid(a) + jax.nn.log_sigmoid(b), (a > -EDGE_SPAN) & (b > -EDGE_SPAN)


def metrics_init(dtype, n_stands: int = 1):
    """The accumulators before the first step (``n_stands``: the trip's stands, static)."""
    big = jnp.asarray(1e30, dtype)
    z = jnp.zeros((), dtype)
    zs = jnp.zeros((int(n_stands),), dtype)
    return dict(st_s0=zs, st_z0=zs, st_s3=zs, st_z3=zs, z_rig_hat=z,
                p_win_max=-big, p_win_min=big, p_min=big, p_max=-big, power_peak=z,
                sat_steps=z, n_steps=z, bit_rise_end=z, diverged=jnp.zeros((), bool),
                # smooth statistics over the window for gradient-based tuning
                hi_max=-big, hi_sum=z, lo_max=-big, lo_sum=z, win_n=z, win_sum=z,
                sw_n=z, sw_sum=z, sw_sum2=z, shi_max=-big, shi_sum=z, slo_max=-big, slo_sum=z,
                sat_excess2=z, slips_min=big, slips_max=-big, p_abs_min=big, watch_min=big, watch_max=-big)


def _lse_update(m, s, x, mask, name):
    """Online log-sum-exp: running max ``m`` and sum ``s`` of exp(x - m) over masked samples."""
    m_new = jnp.where(mask, jnp.maximum(m, x), m)
    shift = jnp.where(mask, jnp.minimum(m - m_new, 0.0), 0.0)
    s_new = jnp.where(mask, s * jnp.exp(shift) + jnp.exp(jnp.where(mask, x - m_new, 0.0)), s)
    return {f"{name}_max": m_new, f"{name}_sum": s_new}


def accumulate(acc, *, p_bh, p_static, power, u, u_cmd, u_max, slips, in_win, recorded, bit_rise,
               p_abs_min, soft_tau: float, soft_win=None, live=True, p_watch=None):
    """The accumulators after one plant step with bottom-hole pressure ``p_bh`` (Pa), drive
    power ``power`` (W), applied voltage ``u`` against the command ``u_cmd``; ``in_win``: the
    step is in the metric window; ``recorded``: 0 <= t <= sim.t_record; ``live``: t <=
    sim.t_record (a divergence or the bit's travel after it is not the run's); ``p_abs_min``:
    the step's lowest absolute pressure in the mud; ``p_watch``: the watch cell's pressure
    deviation (None without a column below the bit); ``soft_win``: the step's ``(log_w,
    near)`` of :func:`soft_window` (None: the hard window ``in_win``)."""
    log_w, near = (jnp.zeros_like(p_bh), in_win) if soft_win is None else soft_win
    w = jnp.where(near, jnp.exp(log_w), 0.0)
    dev = p_bh - p_static
    in_slips = recorded & slips
    sat = ~slips & (jnp.abs(u - u_cmd) > 1e-3 * (1.0 + jnp.abs(u_cmd)))   # drive limited the command
    return dict(
        acc,     # the stands' latches (track_stands) pass through
        p_win_max=jnp.where(in_win, jnp.maximum(acc["p_win_max"], p_bh), acc["p_win_max"]),
        p_win_min=jnp.where(in_win, jnp.minimum(acc["p_win_min"], p_bh), acc["p_win_min"]),
        p_max=jnp.where(recorded, jnp.maximum(acc["p_max"], p_bh), acc["p_max"]),
        p_min=jnp.where(recorded, jnp.minimum(acc["p_min"], p_bh), acc["p_min"]),
        power_peak=jnp.where(recorded, jnp.maximum(acc["power_peak"], jnp.abs(power)), acc["power_peak"]),
        sat_steps=acc["sat_steps"] + jnp.where(recorded & sat, 1.0, 0.0),
        n_steps=acc["n_steps"] + jnp.where(recorded, 1.0, 0.0),
        bit_rise_end=jnp.where(live, bit_rise, acc["bit_rise_end"]),
        diverged=acc["diverged"] | (live & (~jnp.isfinite(p_bh) | (jnp.abs(p_bh - p_static) > 1e8))),
        # online log-sum-exp of +-(p - p_static)/tau + log w over the soft window (running-max
        # form): log sum w exp(+-(p - p_static)/tau)
        **_lse_update(acc["hi_max"], acc["hi_sum"], dev / soft_tau + log_w, near, "hi"),
        **_lse_update(acc["lo_max"], acc["lo_sum"], -dev / soft_tau + log_w, near, "lo"),
        win_n=acc["win_n"] + jnp.where(in_win, 1.0, 0.0),
        win_sum=acc["win_sum"] + jnp.where(in_win, dev, 0.0),
        sw_n=acc["sw_n"] + w, sw_sum=acc["sw_sum"] + w * dev, sw_sum2=acc["sw_sum2"] + w * dev * dev,
        **_lse_update(acc["shi_max"], acc["shi_sum"], dev / soft_tau, in_slips, "shi"),
        **_lse_update(acc["slo_max"], acc["slo_sum"], -dev / soft_tau, in_slips, "slo"),
        sat_excess2=acc["sat_excess2"] + jnp.where(recorded & ~slips, ((u_cmd - u) / u_max) ** 2, 0.0),
        slips_min=jnp.where(recorded & slips, jnp.minimum(acc["slips_min"], p_bh), acc["slips_min"]),
        slips_max=jnp.where(recorded & slips, jnp.maximum(acc["slips_max"], p_bh), acc["slips_max"]),
        p_abs_min=jnp.where(recorded, jnp.minimum(acc["p_abs_min"], p_abs_min), acc["p_abs_min"]),
        watch_min=(acc["watch_min"] if p_watch is None
                   else jnp.where(recorded, jnp.minimum(acc["watch_min"], p_watch), acc["watch_min"])),
        watch_max=(acc["watch_max"] if p_watch is None
                   else jnp.where(recorded, jnp.maximum(acc["watch_max"], p_watch), acc["watch_max"])),
    )


def track_stands(acc, *, k, tau, ref, dt, spooled, v_rig_hat, live):
    """The drum's spooled length [m] and the controller's heave estimate integrated to a
    position (``v_rig_hat`` [m/s], the heave filter's velocity, summed over the plant steps)
    latched at each stand's start (the last live step with ``tau <= t0 + dt``: the first step
    of stands after the first) and at its planned end (the last live step with ``tau <= t3``),
    in arrays over the stands (``k``: the stand's index from
    :func:`jaxtrip.model.reference.stand_clock`)."""
    n = acc["st_s0"].shape[0]
    this = jnp.arange(n) == k
    start = this & live & (tau <= ref.t0 + dt)
    end = this & live & (tau <= ref.t3)
    z_hat = acc["z_rig_hat"] + v_rig_hat * dt
    return dict(acc, z_rig_hat=z_hat,
                st_s0=jnp.where(start, spooled, acc["st_s0"]), st_z0=jnp.where(start, z_hat, acc["st_z0"]),
                st_s3=jnp.where(end, spooled, acc["st_s3"]), st_z3=jnp.where(end, z_hat, acc["st_z3"]))


def stand_progress(acc, *, ref, active, n_lines, t_connection, t_end):
    """Achieved motion against the plan, per stand (SI).

    The hoisted distance of stand k is the drive's travel in the frame its reference is
    given in, from the stand's start to its planned end t3: the block's travel from the drum,
    ``2 / n_lines`` times the spooled length (Sec. 2.2, the block and tackle), plus, when the
    hoist compensates (``control.active`` = 1: the reference is relative to the seabed;
    constant hoisting: relative to the drill floor), the heave the controller estimated over
    the stand. That is the integral of the loop's own velocity, v_t_hat = gamma w + v_rig_hat
    (ch. 5, with the heave estimate of ch. 6), so it measures what the drive made good against
    the command: the drive's power and voltage limits and the loop's lag. The heave filter's
    drift (a position error of the estimate, there in a position hold too), the crown
    compensator's stroke and the string's stretch do not enter it. Returns ``stand_travel`` (n_stands,) [m, along the
    trip direction], ``travel_frac`` = stand_travel / stand_length, ``stand_time`` (n_stands,)
    [s]: the planned ``t3 - t0`` where the stand reached ``1 - TRAVEL_TOL`` of the plan, else
    that time at the stand's achieved mean speed, ``(t3 - t0) / travel_frac`` (the stand
    finished at the speed the drive made good; fraction floored at MIN_TRAVEL_FRAC), and
    ``trip_time`` (achieved: stand times plus ``t_connection`` each) beside ``trip_time_plan``
    (:func:`jaxtrip.model.reference.trip_duration`). A reference that does not move (a
    position hold) reaches its plan by definition (fraction 1). A stand whose planned end lies
    after the recorded run's end ``t_end`` was not covered: its travel and fraction are NaN (no
    number, never a partial stand's), its time the planned one, and ``travel_frac_min`` is over
    the covered stands (NaN if none; a sweep sizes its runs to cover every stand)."""
    n = acc["st_s0"].shape[0]
    travel = ref.direction * (2.0 / n_lines * (acc["st_s3"] - acc["st_s0"]) + active * (acc["st_z3"] - acc["st_z0"]))
    moving = (ref.t3 > ref.t0) & (ref.stand_length > 0)
    t_move = ref.t3 - ref.t0
    covered = ref.t3 + jnp.arange(n) * (t_move + t_connection) <= t_end
    frac = jnp.where(moving, travel / jnp.where(moving, ref.stand_length, 1.0), 1.0)
    reached = ~covered | (frac >= 1.0 - TRAVEL_TOL)
    stand_time = jnp.where(reached, t_move, t_move / jnp.maximum(frac, MIN_TRAVEL_FRAC))
    frac = jnp.where(covered, frac, jnp.nan)
    return {"stand_travel": jnp.where(covered, jnp.where(moving, travel, 0.0), jnp.nan), "travel_frac": frac,
            "stand_time": stand_time,
            "travel_frac_min": jnp.where(jnp.any(covered), jnp.min(jnp.where(covered, frac, jnp.inf)), jnp.nan),
            "trip_time": jnp.sum(stand_time) + n * t_connection, "trip_time_plan": n * (t_move + t_connection)}


def _soft_range(acc, hi: str, lo: str, soft_tau):
    """tau (log-sum-exp of +x + log-sum-exp of -x) from two online accumulators (at least the
    samples' range when they are unweighted; weights below 1 can take it below)."""
    has = acc[f"{hi}_sum"] > 0
    soft_hi = jnp.where(has, acc[f"{hi}_max"], 0.0) + jnp.log(jnp.where(has, acc[f"{hi}_sum"], 1.0))
    soft_lo = jnp.where(has, acc[f"{lo}_max"], 0.0) + jnp.log(jnp.where(has, acc[f"{lo}_sum"], 1.0))
    return soft_tau * (soft_hi + soft_lo)


def finish_metrics(acc, *, p_static, t1, t2, complete, rms_persist, diverged_twin,
                   soft_tau: float, soft_sq=jnp.nan):
    """The run's metrics (SI) from the final accumulators (see
    :func:`jaxtrip.model.trip.simulate_trip`); a window the run does not cover (``complete``
    False) gives NaN for the window's metrics, never the partial window's number; ``soft_sq``:
    the twin's squared pressure difference summed with the soft window's weights (NaN
    without the twin). The trip times are :func:`stand_progress`'s."""
    n_rec = jnp.maximum(acc["n_steps"], 1.0)
    metrics = dict(
        dp_bh=acc["p_win_max"] - acc["p_win_min"], rms_persist=rms_persist,
        p_min_rel=acc["p_min"] - p_static, p_max_rel=acc["p_max"] - p_static,
        peak_power=acc["power_peak"], saturated_frac=acc["sat_steps"] / n_rec,
        bit_travel=acc["bit_rise_end"], t1=t1, t2=t2,
        diverged=acc["diverged"] | diverged_twin, p_static=p_static, p_abs_min=acc["p_abs_min"],
    )
    watched = acc["watch_max"] > -1e29      # a column below the bit (sim.x_watch): else NaN
    metrics["p_watch_min_rel"] = jnp.where(watched, acc["watch_min"], jnp.nan)
    metrics["p_watch_max_rel"] = jnp.where(watched, acc["watch_max"], jnp.nan)
    had_slips = acc["slips_max"] > -1e29
    metrics["p_slips_min_rel"] = jnp.where(had_slips, acc["slips_min"] - p_static, jnp.nan)
    metrics["p_slips_max_rel"] = jnp.where(had_slips, acc["slips_max"] - p_static, jnp.nan)
    n_w = jnp.maximum(acc["win_n"], 1.0)
    has_win = acc["win_n"] > 0
    metrics["dp_bh"] = jnp.where(has_win, metrics["dp_bh"], 0.0)      # a window between two samples
    metrics["soft_dp"] = jnp.where(has_win, _soft_range(acc, "hi", "lo", soft_tau), 0.0)
    sw = jnp.maximum(acc["sw_n"], 1e-30)
    mean_sw = acc["sw_sum"] / sw
    metrics["p_win_std"] = sqrt0(acc["sw_sum2"] / sw - mean_sw ** 2)
    mean_w = acc["win_sum"] / n_w
    metrics["p_win_mean_rel"] = jnp.where(has_win, mean_w, jnp.nan)   # the steady swab at calm sea
    metrics["soft_slips_swing"] = jnp.where(had_slips, _soft_range(acc, "shi", "slo", soft_tau), jnp.nan)
    metrics["soft_rms_persist"] = jnp.where(jnp.isfinite(rms_persist), sqrt0(soft_sq / sw), jnp.nan)
    metrics["sat_excess_rms"] = sqrt0(acc["sat_excess2"] / n_rec)
    metrics["window_complete"] = complete
    for k in ("dp_bh", "rms_persist", "soft_dp", "p_win_std", "p_win_mean_rel", "soft_rms_persist"):
        metrics[k] = jnp.where(complete, metrics[k], jnp.nan)
    return metrics


def hold_metrics(p_dec, t_dec, t0, p_static, chi_gammas, dtype, t_end=jnp.inf):
    """Position-hold measures (8.1): the rms of the pressure's oscillation about its mean over
    ``t0`` <= t <= ``t_end`` and chi(gamma), the fraction of samples beyond gamma times that
    rms, from the decimated series ``p_dec`` at times ``t_dec``."""
    p_rel = p_dec.reshape(-1) - p_static
    w = ((t_dec >= t0) & (t_dec <= t_end)).astype(dtype)
    nw = jnp.maximum(jnp.sum(w), 1.0)
    mean = jnp.sum(w * p_rel) / nw
    dev = p_rel - mean                                   # oscillation about the mean level
    rms = jnp.sqrt(jnp.sum(w * dev * dev) / nw)
    out = {"rms_hold": rms}
    for gmm in chi_gammas:
        out[f"chi_{gmm}"] = jnp.sum(w * (jnp.abs(dev) > gmm * rms)) / nw
    return out


def detrended_range(p_rel, t, t1, t2):
    """The detrended delta p: max - min over the window [t1, t2] of the pressure less its
    least-squares straight line over the same samples (``p_rel`` [Pa], every plant step's
    deviation from static at times ``t`` [s], the samples of ``dp_bh``). At calm sea the active
    trip's window holds the annulus's ringing on a physical drift (the open bore drains through
    the float, -0.032 bar/s over the Table 8.2 window at 1 m/s): ``dp_bh`` counts the drift's
    fall over the window, this one only the oscillation about the line. It is not a bound on
    ``dp_bh``: where the window opens on a ringing trough below the line (Table 8.2, Hs 0,
    1 m/s: 1.31 against 1.25 bar) it is the larger. Equal to ``dp_bh`` for a window without
    trend; a hard max/min (not a tuning objective); 0 for an empty window."""
    w = (t >= t1) & (t <= t2)
    n = jnp.maximum(jnp.sum(w), 1).astype(p_rel.dtype)
    t_m = jnp.sum(jnp.where(w, t, 0.0)) / n
    p_m = jnp.sum(jnp.where(w, p_rel, 0.0)) / n
    tc = jnp.where(w, t - t_m, 0.0)
    stt = jnp.sum(tc * tc)
    slope = jnp.sum(tc * jnp.where(w, p_rel - p_m, 0.0)) / jnp.where(stt > 0, stt, 1.0)
    r = p_rel - p_m - slope * (t - t_m)
    big = jnp.asarray(jnp.inf, p_rel.dtype)
    rng = jnp.max(jnp.where(w, r, -big)) - jnp.min(jnp.where(w, r, big))
    return jnp.where(jnp.any(w), rng, 0.0)
