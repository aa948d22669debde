"""Static mud profiles and the pressure forces of a schematic's shoulders, shared by the
step of :mod:`jaxtrip.model.downhole` (deviations are stored against these profiles)."""
from __future__ import annotations

import jax.numpy as jnp


def _p_static_annulus(grid, x):
    """Static absolute pressure in the annulus at depth x."""
    return grid.p_top + grid.rho_a * grid.g_axial * x


def _p_static_bb(grid, x):
    """Static absolute pressure in the below-bit region at depth x."""
    return grid.p_bb_static_bit0 + grid.rho_bb * grid.g_axial * (x - grid.x_bit0)


def _p_static_bore(grid, x):
    """Reference profile of the bore at well depth x: full pipe, p_atm at the t = 0 top."""
    return grid.p_atm + grid.rho_i * grid.g_axial * x


def _cavitates(grid) -> bool:
    return grid.bore_top != "closed_linear"


def _floored(grid, p_dev, p_static_abs):
    """The pressure a (possibly cavitated) cell exerts: never below the vapour pressure."""
    if not _cavitates(grid):
        return p_dev
    return jnp.maximum(p_dev, grid.p_vap - p_static_abs)


def _bb_static_at_bit(grid, bit_rise):
    return _p_static_bb(grid, grid.x_bit0 - bit_rise)


def _shoulder_forces(grid, p_a, p_i, bit_rise, level):
    """Upward force (N) per string node of the mud on a schematic's shoulders: the annulus
    pressure on each outer step, the bore pressure on each inner step (gauge, the exerted
    deviations of the cell holding it on the static profile at its depth; a step above the
    bore's mud level, ``level`` m below the pipe top, sees the surface pressure)."""
    sec = grid.sections
    x = sec.sh_depth - bit_rise
    p_ann = _p_static_annulus(grid, x) + sec.sh_cell @ p_a
    p_surf = grid.p_atm if grid.bore_top == "open" else grid.p_vap
    p_bore = jnp.where(sec.sh_depth > level, _p_static_bore(grid, x) + sec.sh_cell @ p_i, p_surf)
    force = -(p_ann - grid.p_atm) * sec.sh_dA_o - (p_bore - grid.p_atm) * sec.sh_dA_i
    return force @ sec.sh_node_w


def _bore_top_area(grid):
    """Bore area at the pipe top (where the free surface is lumped)."""
    return grid.A_i if grid.sections is None else grid.sections.A_i_top
