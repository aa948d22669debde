"""The hoist on its own (thesis Section 4.1): :func:`simulate_hoist` runs
:func:`jaxtrip.model.hoist.hoist_step` in a ``lax.scan`` under prescribed voltage, hook load and
rig heave, and :func:`energy_account` closes the run's energy balance (sources = stored +
losses), the independent check that the exact Lagrange equations of :mod:`jaxtrip.model.hoist`
(with their velocity-squared terms) conserve energy.
"""
from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp

from .hoist import (_G, HoistInputs, HoistState, hoist_outputs, hoist_step, initial_state)
from .params import HoistParams

__all__ = ["sinusoidal_heave", "simulate_hoist", "energy_account"]


# ----------------------------------------------------------------------------------------------
# Simulation
# ----------------------------------------------------------------------------------------------

def sinusoidal_heave(amp, period) -> Callable:
    """t -> (z, v, a) of z = amp sin(2 pi t / period) (up positive)."""
    def fn(t):
        om = 2.0 * jnp.pi / period
        return amp * jnp.sin(om * t), amp * om * jnp.cos(om * t), -amp * om * om * jnp.sin(om * t)
    return fn


def _as_fn(x) -> Callable:
    return x if callable(x) else (lambda t: x)


def simulate_hoist(hp: HoistParams, cmc_free, u, F_hl, heave, duration: float, dt: float, *,
                   state0: HoistState | None = None, F_hl0=None, g=_G, z_block0=0.0,
                   save_every: int = 1) -> dict:
    """Run :func:`hoist_step` with ``jax.lax.scan``.

    ``u``, ``F_hl``: constants or callables of t; ``heave``: (amp, period) for a sinusoid, a
    callable t -> (z, v, a), or None. Inputs of step k -> k+1 are taken at t_{k+1}. ``F_hl0`` (CMC
    charge) defaults to F_hl(0). ``duration``, ``dt``, ``save_every`` are static. Returns a dict
    with ``t`` (n_save + 1,), ``state`` (:class:`HoistState` of arrays), ``inputs``
    (:class:`HoistInputs` of arrays), ``out`` (:func:`hoist_outputs` along the trace), ``dt``.
    """
    n_steps = int(round(duration / dt))
    if n_steps % save_every:
        raise ValueError("duration / dt must be a multiple of save_every")
    n_save = n_steps // save_every
    u_fn, F_fn = _as_fn(u), _as_fn(F_hl)
    if heave is None:
        h_fn = lambda t: (0.0 * t, 0.0 * t, 0.0 * t)  # noqa: E731
    elif callable(heave):
        h_fn = heave
    else:
        h_fn = sinusoidal_heave(*heave)
    F0_ref = F_fn(0.0) if F_hl0 is None else F_hl0
    x0 = initial_state(hp) if state0 is None else state0
    dtype = jnp.asarray(x0.spooled).dtype

    def inputs_at(t):
        z, v, a = h_fn(t)
        return HoistInputs(u=jnp.asarray(u_fn(t), dtype), F_hl=jnp.asarray(F_fn(t), dtype),
                           z_wt=jnp.asarray(z, dtype), v_wt=jnp.asarray(v, dtype),
                           a_wt=jnp.asarray(a, dtype), F_hl0=jnp.asarray(F0_ref, dtype),
                           g=jnp.asarray(g, dtype))

    x0 = jax.tree_util.tree_map(lambda a: jnp.asarray(a, dtype), x0)

    def inner(carry, _):
        x, k = carry
        t = (k + 1).astype(dtype) * dt
        return (hoist_step(x, inputs_at(t), hp, cmc_free, dt), k + 1), None

    def outer(carry, _):
        carry, _ = jax.lax.scan(inner, carry, None, length=save_every)
        return carry, carry[0]

    _, xs = jax.lax.scan(outer, (x0, jnp.asarray(0, jnp.int32)), None, length=n_save)
    states = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), x0, xs)
    t = jnp.arange(n_save + 1, dtype=dtype) * (dt * save_every)
    inputs = jax.vmap(inputs_at)(t)
    out = jax.vmap(lambda x, i: hoist_outputs(x, i, hp, cmc_free, z_block0))(states, inputs)
    return dict(t=t, state=states, inputs=inputs, out=out)


# ----------------------------------------------------------------------------------------------
# Energy account
# ----------------------------------------------------------------------------------------------

def _cumtrapz(p, t):
    dt = jnp.diff(t)
    return jnp.concatenate([jnp.zeros_like(p[:1]), jnp.cumsum(0.5 * (p[1:] + p[:-1]) * dt)])


def energy_account(trace: dict, hp: HoistParams, cmc_free) -> dict:
    """Cumulative energies [J] over a :func:`simulate_hoist` trace, inertial (seabed) frame.

    Sources: ``E_el`` = int u i_a; ``W_hl`` = -int F_hl v_block_abs (work of the hook load on the
    blocks); ``W_rig`` = int F_crown_support v_wt (power the moving rig feeds in through the CMC or,
    locked, the structure; the drum is carried by the rig but only its rotation is modelled).
    Stored (changes from t = 0): ``dT_rot`` = J_tot w^2/2 (motor + drum + sheaves), ``dT_blocks``
    (crown + travelling block, absolute velocities), ``dV_grav`` (blocks, absolute heights),
    ``dV_spring`` = k_c s^2/2 - F0 s, ``dE_mag`` = L_a i^2/2. Losses: ``L_R`` = int R_a i^2,
    ``L_B`` = int B_a w^2, ``L_fric`` = -int tau_f w, ``L_damper`` = int b_c (ds/dt)^2 (free only),
    ``L_conv`` = int (K_v - K_t) i w (zero when K_v = K_t in SI units).
    ``residual`` = sources - stored - losses; ``closure`` = residual[-1] / E_el[-1].
    Powers are integrated with the trapezoid rule on the trace samples.
    """
    t, x, i, o = trace["t"], trace["state"], trace["inputs"], trace["out"]
    free = jnp.asarray(cmc_free) > 0.5
    E_el = _cumtrapz(i.u * x.i_a, t)
    W_hl = _cumtrapz(-i.F_hl * o["v_block_abs"], t)
    W_rig = _cumtrapz(o["F_crown_support"] * i.v_wt, t)
    T_rot = 0.5 * o["J_tot"] * x.omega_m ** 2
    T_bl = 0.5 * hp.m_c * o["v_crown_abs"] ** 2 + 0.5 * hp.m_t * o["v_block_abs"] ** 2
    V_gr = i.g * (hp.m_c * o["z_crown_abs"] + hp.m_t * o["z_block_abs"])
    F0 = hp.cmc_preload * ((hp.m_t + hp.m_c) * i.g + i.F_hl0)
    V_sp = 0.5 * hp.k_c * x.crown_stroke ** 2 - F0 * x.crown_stroke
    E_mag = 0.5 * hp.L_a * x.i_a ** 2
    d0 = lambda a: a - a[0]  # noqa: E731
    L_R = _cumtrapz(hp.R_a * x.i_a ** 2, t)
    L_B = _cumtrapz(hp.B_a * x.omega_m ** 2, t)
    L_f = _cumtrapz(-o["tau_f"] * x.omega_m, t)
    L_d = _cumtrapz(jnp.where(free, hp.b_c * x.crown_stroke_rate ** 2, 0.0), t)
    L_c = _cumtrapz((hp.K_v - hp.K_t) * x.i_a * x.omega_m, t)
    src = E_el + W_hl + W_rig
    stored = d0(T_rot) + d0(T_bl) + d0(V_gr) + d0(V_sp) + d0(E_mag)
    loss = L_R + L_B + L_f + L_d + L_c
    res = src - stored - loss
    return dict(E_el=E_el, W_hl=W_hl, W_rig=W_rig, dT_rot=d0(T_rot), dT_blocks=d0(T_bl),
                dV_grav=d0(V_gr), dV_spring=d0(V_sp), dE_mag=d0(E_mag), L_R=L_R, L_B=L_B,
                L_fric=L_f, L_damper=L_d, L_conv=L_c, sources=src, stored=stored, losses=loss,
                residual=res, closure=res[-1] / E_el[-1])
