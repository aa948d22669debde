"""Steady surge and swab of the model's own annulus, without heave or time stepping: the
pressure change at the bit of a closed-end string moving at constant speed v (up-positive).

In steady flow every annulus face carries the mud the string displaces below it,
``Q = -A_o v`` (``A_o`` the string's outer area at the face; closed end: nothing through the
bit, the conservative case for tripping out, whose float would let the bore drain and ease
the swab), and its momentum balance of :func:`jaxtrip.model.downhole.downhole_step` at rest
gives ``p_below - p_above = ell perim_a / A_a tau_w(u - alpha v)`` with the face's own
Herschel-Bulkley law (``tab_a``, the Poiseuille part; the annular Couette shear acts on the
pipe only). The sum over the faces is the change at the bit: a trip out (v > 0) swabs (< 0).
This is what a long enough stand settles to in :func:`~jaxtrip.model.open_loop.simulate_string_well`
with ``well.bore_top = "closed_linear"`` (tested), at the cost of one grid build.
"""
from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from . import downhole
from .rheology import wall_stress

__all__ = ["steady_pressure_change"]


def _change(grid, speeds):
    A_o = grid.perim_o * grid.perim_o / (4.0 * jnp.pi)                       # pi r_o^2 per face
    u = -A_o[None, :] * speeds[:, None] / grid.A_a[None, :]
    x = u - grid.alpha_a[None, :] * speeds[:, None]
    tau = wall_stress(x, grid.tab_a)
    return jnp.sum(grid.face_len * grid.perim_a / grid.A_a * tau, axis=1)


@functools.partial(jax.jit, static_argnames=("n_cells", "n_bha_cells"))
def _steady(well, speeds, n_cells: int, n_bha_cells: int):
    grid = downhole.make_grid(well, n_cells, jnp.float64 if jax.config.jax_enable_x64 else jnp.float32,
                              n_bha_cells=n_bha_cells)
    return _change(grid, speeds)


def steady_pressure_change(well, speeds, n_cells: int, n_bha_cells: int = 2):
    """Steady closed-end pressure change at the bit (Pa) for each speed of ``speeds`` (m/s,
    up-positive: > 0 trips out and swabs) on the model's grid of ``well`` (compiled once per
    cell count and number of speeds)."""
    return _steady(well, jnp.asarray(speeds), n_cells=int(n_cells), n_bha_cells=int(n_bha_cells))
