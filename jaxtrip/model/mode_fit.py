"""The well's hydraulic mode identified from the model itself: a damped-sinusoid fit to the
bottom-hole pressure's ringing after the ramp-up of an Hs-0 closed-loop trip.

The ramp of the tripping reference (6.13) excites the annulus's quarter-wave mode (the mud
column from the open top to the closed well bottom): after the ramp ends at t1 the pressure
rings about its swab level while the string moves at constant speed. Over [t1, t1 + T_fit]
(inside the hold [t1, t2], where the reference's acceleration is 0) :func:`identify_mode`
fits

    p_bh(t) - p_static = c0 + c1 (t - t1) + A exp(-sigma (t - t1)) cos(omega_d (t - t1) + phi)

by least squares (``scipy.optimize.curve_fit``, started from the derived quarter-wave
frequency and a few phases, the best kept); the linear term takes the slow drift of the swab
level (the controller's tracking error settling, the string shortening in the hole). It
returns the damped period ``T_d = 2 pi / omega_d``, the decay time ``1/sigma`` and the damping
ratio ``zeta = sigma / sqrt(sigma^2 + omega_d^2)``: the inputs of the ZV/ZVD shapers
(:mod:`jaxtrip.model.reference_family`), beside the derived estimate ``4 (L_d + L_bb)/c_a``
(:mod:`jaxtrip.model.derived`).

The fit sees the model's own mode: the BHA's narrower annulus, the lumped below-bit volume,
the float valve, the Herschel-Bulkley friction and the grid's dispersion. The friction is
nonlinear (a yield stress), so the damping depends on the amplitude (the trip's
acceleration); the period hardly does.
"""
from __future__ import annotations

import dataclasses
import math

import jax
import numpy as np

from .derived import derived_values
from .params import Params
from .reference import make_reference
from .trip import simulate_trip

__all__ = ["ModeFit", "fit_damped_sinusoid", "identify_mode"]


@dataclasses.dataclass(frozen=True)
class ModeFit:
    """A fitted mode: ``period_s`` (damped), ``damping`` (ratio), ``decay_s`` (1/sigma),
    ``amplitude_bar`` at the window start, ``rms_residual_bar`` of the fit, the window
    ``t_fit`` [s], and the derived quarter-wave period ``derived_period_s`` with the relative
    difference ``period_s / derived_period_s - 1``."""

    period_s: float
    damping: float
    decay_s: float
    amplitude_bar: float
    rms_residual_bar: float
    t_fit: tuple
    derived_period_s: float = math.nan

    @property
    def relative_difference(self) -> float:
        return self.period_s / self.derived_period_s - 1.0


def _model(t, c0, c1, A, sig, om, ph):
    return c0 + c1 * t + A * np.exp(-sig * t) * np.cos(om * t + ph)


def fit_damped_sinusoid(t, y, period_guess: float):
    """Least-squares fit of ``c0 + c1 t + A exp(-sigma t) cos(omega t + phi)`` to ``(t, y)``
    (t from the window start); multi-start over 4 phases and periods 0.8-1.2 x
    ``period_guess``. Returns (period, decay time, damping ratio, |A|, rms residual)."""
    from scipy.optimize import curve_fit

    t = np.asarray(t, float) - float(np.asarray(t)[0])
    y = np.asarray(y, float)
    best = None
    for f in (0.8, 0.9, 1.0, 1.1, 1.2):
        for ph in (0.0, 0.5 * math.pi, math.pi, 1.5 * math.pi):
            p0 = [y.mean(), 0.0, 0.5 * np.ptp(y), 0.1, 2.0 * math.pi / (f * period_guess), ph]
            try:
                popt, _ = curve_fit(_model, t, y, p0=p0, maxfev=20000)
            except RuntimeError:
                continue
            r = float(np.sum((_model(t, *popt) - y) ** 2))
            if popt[3] > 0 and (best is None or r < best[0]):
                best = (r, popt)
    if best is None:
        raise RuntimeError("no damped-sinusoid fit converged")
    r, (c0, c1, A, sig, om, ph) = best
    om = abs(om)
    return 2.0 * math.pi / om, 1.0 / sig, sig / math.hypot(sig, om), abs(A), math.sqrt(r / len(y))


def identify_mode(params: Params | None = None, key=None, *, fit_length: float = 16.0, record_every: int = 7,
                  a_peak: float | None = None) -> ModeFit:
    """Identify the hydraulic mode from an Hs-0 closed-loop trip of ``params`` (default
    :class:`Params`; ``a_peak`` overrides ``trip.a_peak``: a faster ramp rings louder and
    reaches t1 sooner). Runs ``simulate_trip`` once, for ``t1 + fit_length`` s (the window
    clipped to the hold [t1, t2]), with a trace every ``record_every`` plant steps, and fits
    the bottom-hole pressure over [t1, t1 + fit_length] (module docstring)."""
    p = Params() if params is None else params
    trip = p.trip if a_peak is None else dataclasses.replace(p.trip, a_peak=float(a_peak))
    ref = make_reference(trip)
    t1, t2 = float(ref.t1), float(ref.t2)
    t_b = min(t1 + float(fit_length), t2)
    if t_b - t1 < 2.0:
        raise ValueError(f"the hold [{t1:.3g}, {t2:.3g}] s is too short to fit a mode; lengthen the stand")
    p = dataclasses.replace(p, trip=trip, waves=dataclasses.replace(p.waves, Hs=0.0),
                            sim=dataclasses.replace(p.sim, duration=float(math.ceil(t_b + 0.5))))
    key = jax.random.PRNGKey(0) if key is None else key
    _, tr = jax.jit(lambda q, k: simulate_trip(q, k, record_every=record_every))(p, key)
    t = np.asarray(tr["t_s"], float)
    y = np.asarray(tr["p_bh_rel_bar"], float)
    m = (t >= t1) & (t <= t_b)
    T_derived = derived_values(p)["T_quarter_annulus_s"]
    T, decay, zeta, A, rms = fit_damped_sinusoid(t[m], y[m], T_derived)
    return ModeFit(period_s=T, damping=zeta, decay_s=decay, amplitude_bar=A, rms_residual_bar=rms,
                   t_fit=(t1, t_b), derived_period_s=T_derived)
