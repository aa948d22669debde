"""Drill string and well hydraulics (thesis ch. 3, eqs. 3.1-3.8), one explicit step.

The grid (two zones, the optional casing, or a well schematic's sections,
:mod:`jaxtrip.model.well_schematic`) is built by :mod:`jaxtrip.model.well_grid`
(re-exported here); this module holds the state and its step.

State (staggered, semi-implicit "symplectic" Euler)
--------------------------------------------------
* string: true axial wall tension per pipe cell ``tension`` (N), velocity per node ``v``;
* annulus (Eulerian, fixed to the well): pressure deviation ``p_a`` per cell and volume flow
  ``q_a`` per face (face 0 = outlet at the top, face n = into the below-bit volume);
* pipe bore (Lagrangian, fixed to the pipe): pressure deviation ``p_i`` per cell and flow
  relative to the pipe ``q_i`` per face (face 0 = the top, face n = the bit float valve, a
  non-return valve (3.3) that only passes pipe -> well flow);
* ``cavity``: gas volume at the top of the bore (air under an open top, vapour under a closed
  one), m^3: the bore level lies ``cavity / A_d`` below the pipe top;
* below-bit volume: the bit cell's pressure deviation ``p_bb`` (bulk modulus beta_bb), volume
  ``A_w L_bb / m + A_bit * bit_rise`` (grows as the bit rises), and with ``sim.n_bb_cells = m
  > 1`` the open-hole column below it to the well bottom, ``p_col`` per cell and ``q_col`` per
  face (up-positive; the bottom is a wall): :mod:`jaxtrip.model.well_grid`, "The open hole
  below the bit". ``m = 1`` is the lumped volume of the thesis.

Pressures are stored as deviations from the static profile of each column (annulus from
p_atm + p_choke at its top, bore from p_atm at the pipe top, each with its own density), so
hydrostatics is exact by construction and float32 keeps ~1 Pa resolution at 170 bar.

No liquid under tension
-----------------------
A liquid column cannot hold tension. Unless ``well.bore_top = "closed_linear"`` (the thesis's
linear column, kept as a named option), every cell (annulus, bore, below the bit) cavitates:
its stored deviation may fall below the vapour-pressure floor, the difference being a vapour
volume (floor - p) V / beta, but the pressure it exerts is max(p, floor). Volume is conserved
exactly and inflow first refills the cavity. The bore top is a free surface: open (default:
tripping out with the pump off and the pipe open above the rotary) the surface is at p_atm,
mud drains down through the float into the growing below-bit volume and air fills the bore;
closed, a vapour cavity opens under the cap when the top would go below p_vap. The surface
is lumped at the top face: its pressure is the surface pressure minus the head of the
missing column (rho_d g cavity / A_d), so hydrostatics below it stays exact.

Physics choices (see docs/physics.md, "Modelling choices")
------------------------------------------------
* Wall friction (:mod:`jaxtrip.model.rheology`): exact steady Herschel-Bulkley laws, blended into
  transitional and turbulent flow (API RP 13D, ``well.friction``); the annulus is concentric:
  fixed-wall (Poiseuille) flow on u - alpha v_p, with alpha the mean velocity fraction of
  annular Couette flow, the pipe taking its exact share of the Poiseuille wall force plus the
  annular Couette shear (:func:`jaxtrip.model.rheology.concentric_factors`). The string's drag is
  the same wall shear seen from the pipe (action and reaction in the same step).
* Forces on the string are true-wall-tension forces: gravity in air, wall shear, the bit
  pressure force (p_bb - p_atm) A_bit - (p_i - p_atm) A_d - (p_sh - p_atm)(A_bit - A_o), and
  under a closed top the bore pressure on the cap. Buoyancy follows (tested).
* The pipe-expansion coupling terms of (3.5) and (3.7) are dropped: the thesis's beta are
  *effective* bulk moduli that already lump wall compliance, and the cross term (annulus
  area changing with bore pressure) is about 1e-13 m^2/Pa against A/beta ~ 1e-11 m^2/Pa.
* The mud inside the pipe moving with the pipe feels the pipe's acceleration (pipe frame).
* The pipe moves through the Eulerian annulus by at most a few stands: the annulus geometry
  (shoulder cell) follows the initial BHA position.
"""
from __future__ import annotations

import jax.numpy as jnp

from .pytree import pytree_dataclass
from .mud_statics import (_bb_static_at_bit, _bore_top_area, _cavitates, _floored, _p_static_annulus,  # noqa: F401
                          _p_static_bb, _p_static_bore, _shoulder_forces)
from .rheology import V_SECANT, implicit_friction_update
from .well_grid import DownholeGrid, check_cfl, grid_sizes, make_grid, wave_speeds, zone_lengths  # noqa: F401

__all__ = ["DownholeGrid", "DownholeState", "make_grid", "static_state", "hook_load",
           "bottom_hole_pressure", "well_bottom_pressure", "downhole_step", "check_cfl", "grid_sizes", "wave_speeds",
           "bore_top_pressure", "bore_level", "watch_index", "watch_deviation"]


@pytree_dataclass
class DownholeState:
    """Dynamic state of the string and the mud (see module docstring for layout)."""

    tension: jnp.ndarray   # (n_p,) N
    v: jnp.ndarray         # (n_p+1,) m/s, up-positive
    top_rise: jnp.ndarray  # m, displacement of the string top (up)
    bit_rise: jnp.ndarray  # m, displacement of the bit (up)
    p_a: jnp.ndarray       # (n,) Pa deviation (stored: below the vapour floor = cavity)
    q_a: jnp.ndarray       # (n+1,) m^3/s up-positive
    p_i: jnp.ndarray       # (n,) Pa deviation (stored)
    q_i: jnp.ndarray       # (n+1,) m^3/s relative to the pipe, up-positive
    p_bb: jnp.ndarray      # Pa deviation below the bit (stored)
    cavity: jnp.ndarray    # m^3 of gas at the top of the bore (>= 0)
    p_col: jnp.ndarray     # (m-1,) Pa deviation in the column below the bit cell (stored)
    q_col: jnp.ndarray     # (m-1,) m^3/s up-positive, at the top face of each column cell


def _faces_from_nodes(v_nodes, n_faces):
    """Pipe velocity at each hydraulic face: face k <- node k; faces below the pipe <- BHA."""
    n_extra = n_faces - v_nodes.shape[0]
    return jnp.concatenate([v_nodes, jnp.broadcast_to(v_nodes[-1:], (n_extra,))])


def _nodes_from_faces(f_faces, n_nodes):
    """Sum per-face forces onto string nodes (adjoint of :func:`_faces_from_nodes`)."""
    head = f_faces[:n_nodes - 1]
    tail = jnp.sum(f_faces[n_nodes - 1:], keepdims=True)
    return jnp.concatenate([head, tail])


def _set_first(x, value):
    return jnp.concatenate([jnp.asarray(value, x.dtype)[None], x[1:]])


def _set_last(x, value):
    return jnp.concatenate([x[:-1], jnp.asarray(value, x.dtype)[None]])


def _bore_floored(grid, state):
    """Exerted bore pressures: cells whose centre lies above the bore level hold no mud (the
    free surface is lumped at the top face; their deviation is the virtual hydrostatic
    continuation of the column below), so only the wet cells cavitate."""
    p_stat = _p_static_bore(grid, grid.x_cell - state.top_rise)
    wet = grid.x_cell > bore_level(state, grid)
    return jnp.where(wet, _floored(grid, state.p_i, p_stat), state.p_i), p_stat, wet


def _exerted(grid, state):
    """(p_a, p_i, p_bb, p_abs_min): the deviations every cell exerts (vapour floor) and the
    lowest absolute pressure anywhere in the mud (annulus cells, the wet bore cells, the
    below-bit volume), Pa."""
    p_a = _floored(grid, state.p_a, grid.p_stat_a)
    p_i, p_stat_i, wet = _bore_floored(grid, state)
    p_stat_bb = _bb_static_at_bit(grid, state.bit_rise)
    p_bb = _floored(grid, state.p_bb, p_stat_bb)
    p_abs_min = jnp.minimum(jnp.minimum(jnp.min(grid.p_stat_a + p_a),
                                        jnp.min(jnp.where(wet, p_stat_i + p_i, jnp.inf))), p_stat_bb + p_bb)
    if state.p_col.shape[0]:    # the column below the bit cell (static count)
        p_col = _floored(grid, state.p_col, _p_static_bb(grid, grid.col_x))
        p_abs_min = jnp.minimum(p_abs_min, jnp.min(_p_static_bb(grid, grid.col_x) + p_col))
    else:
        p_col = state.p_col
    return p_a, p_i, p_bb, p_col, p_abs_min


def _bha_pressure_force(grid, p_bb, p_i_bottom, p_a_shoulder, bit_rise):
    """Upward pressure force on the BHA (N), all pressures gauge (the string top is in air):
    below-bit pressure on the full bit face, minus the bore pressure on the bore area, minus
    the annulus pressure on the shoulder at the BHA top. Deviations are the exerted ones."""
    x_bit = grid.x_bit0 - bit_rise
    x_sh = grid.x_shoulder0 - bit_rise
    p_face = _p_static_bb(grid, x_bit) + p_bb
    p_bore = _p_static_bore(grid, x_bit) + p_i_bottom
    p_sh = _p_static_annulus(grid, x_sh) + p_a_shoulder
    if grid.sections is not None:   # a schematic: the shoulders act on their own (_shoulder_forces)
        return (p_face - grid.p_atm) * grid.A_bit - (p_bore - grid.p_atm) * grid.sections.A_i_bit
    return ((p_face - grid.p_atm) * grid.A_bit - (p_bore - grid.p_atm) * grid.A_i
            - (p_sh - grid.p_atm) * (grid.A_bit - grid.A_o))


def _surface_deviation(grid, cavity, top_rise):
    """Deviation of the bore's free-surface pressure: the surface pressure (p_atm open, p_vap
    closed) at the level cavity/A_d below the risen pipe top, against the reference profile."""
    p_surf = grid.p_atm if grid.bore_top == "open" else grid.p_vap
    return p_surf - _p_static_bore(grid, cavity / _bore_top_area(grid) - top_rise)


def bore_top_pressure(state: DownholeState, grid: DownholeGrid):
    """Absolute pressure at the top of the bore's mud (Pa): p_atm under an open top, the cap
    pressure (p_vap over a cavity) under a closed one."""
    if grid.bore_top == "open":
        return jnp.full_like(state.p_bb, grid.p_atm)
    p_cell = _p_static_bore(grid, -state.top_rise) + _bore_floored(grid, state)[0][0]
    if grid.bore_top == "closed_linear":
        return p_cell
    return jnp.where(state.cavity > 0.0, grid.p_vap, jnp.maximum(p_cell, grid.p_vap))


def bore_level(state: DownholeState, grid: DownholeGrid):
    """Depth of the mud level in the bore below the pipe top (m)."""
    return state.cavity / _bore_top_area(grid)


def _cap_force(grid, state):
    """Upward force of the bore pressure on a closed pipe top (N); zero if the top is open."""
    if grid.bore_top == "open":
        return jnp.zeros_like(state.p_bb)
    return (bore_top_pressure(state, grid) - grid.p_atm) * _bore_top_area(grid)


def static_state(grid: DownholeGrid) -> DownholeState:
    """Exact discrete static equilibrium: no flow, hydrostatic mud, string hanging still.

    A bore column heavier at the bit than the annulus (rho_d > rho_a with no choke to hold
    it) drains through the float until the two balance: its level starts below the top
    (open top) or under a vapour cavity (closed top)."""
    dtype = grid.node_mass.dtype
    n = grid.face_len.shape[0] - 1
    n_p = grid.node_mass.shape[0] - 1
    z = jnp.zeros((), dtype)
    mismatch = _p_static_bb(grid, grid.x_bit0) - _p_static_bore(grid, grid.x_bit0)
    dev0 = jnp.minimum(mismatch, 0.0) if grid.bore_top != "closed_linear" else z
    head = grid.rho_i * grid.g_axial / _bore_top_area(grid)
    if grid.bore_top == "closed_linear":
        cavity0 = z
    else:
        p_surf_dev = 0.0 if grid.bore_top == "open" else grid.p_vap - grid.p_atm
        cavity0 = jnp.maximum(p_surf_dev - dev0, 0.0) / head
    f_bit = _bha_pressure_force(grid, z, dev0, z, z)
    # node balance T_{j-1} = T_j + W_j, with the BHA: T_{n_p-1} = W_bha - f_bit
    if grid.sections is None:
        below = _set_last(grid.node_weight[1:], grid.node_weight[-1] - f_bit)
    else:
        level0 = cavity0 / _bore_top_area(grid)
        net = grid.node_weight - _shoulder_forces(grid, jnp.zeros(n, dtype), jnp.full(n, dev0, dtype), z, level0)
        below = _set_last(net[1:], net[-1] - f_bit)
    tension = jnp.cumsum(below[::-1])[::-1]
    return DownholeState(tension=tension, v=jnp.zeros(n_p + 1, dtype), top_rise=z, bit_rise=z,
                         p_a=jnp.zeros(n, dtype), q_a=jnp.zeros(n + 1, dtype),
                         p_i=jnp.full(n, dev0, dtype), q_i=jnp.zeros(n + 1, dtype), p_bb=z,
                         cavity=jnp.asarray(cavity0, dtype), p_col=jnp.zeros_like(grid.col_x),
                         q_col=jnp.zeros_like(grid.col_x))


def hook_load(state: DownholeState, grid: DownholeGrid):
    """Force the string exerts on the hook (N, down-positive): top-cell tension plus the
    weight of the top half cell minus the bore pressure on a closed top."""
    return state.tension[0] + grid.node_weight[0] - _cap_force(grid, state)


def bottom_hole_pressure(state: DownholeState, grid: DownholeGrid):
    """The thesis's bottom-hole pressure p_bh (Pa): the pressure under the bit (the bit cell's
    deviation) on the static profile at the well bottom. With the one lumped below-bit volume
    (``sim.n_bb_cells = 1``) this is the pressure at the well bottom; with a column below the
    bit it is the swab/surge the bit imposes, measured against the well bottom's statics (the
    column's own dynamics: :func:`well_bottom_pressure`)."""
    x_bottom = grid.x_bit0 + grid.L_bb0
    p_bb = _floored(grid, state.p_bb, _bb_static_at_bit(grid, state.bit_rise))
    return _p_static_bb(grid, x_bottom) + p_bb


def watch_index(grid: DownholeGrid, x_watch):
    """Index of the below-bit cell holding depth ``x_watch`` (m along the hole, at t = 0): 0 the
    bit cell (also at or above the bit), ``j`` column cell ``j - 1``, the lowest at or below TD."""
    m = grid.col_x.shape[0] + 1
    j = jnp.floor((x_watch - grid.x_bit0) / grid.col_dx)
    return jnp.clip(j, 0, m - 1).astype(jnp.int32)


def watch_deviation(state: DownholeState, grid: DownholeGrid, index):
    """Pressure deviation from static (Pa, as exerted: never below the vapour pressure) of
    below-bit cell ``index`` (:func:`watch_index`)."""
    bit = _floored(grid, state.p_bb, _bb_static_at_bit(grid, state.bit_rise))
    col = _floored(grid, state.p_col, _p_static_bb(grid, grid.col_x))
    return jnp.concatenate([bit[None], col])[index]


def well_bottom_pressure(state: DownholeState, grid: DownholeGrid):
    """Absolute pressure in the lowest below-bit cell, on the static profile at the well
    bottom (Pa); equals :func:`bottom_hole_pressure` with one below-bit cell."""
    if not state.p_col.shape[0]:
        return bottom_hole_pressure(state, grid)
    x_bottom = grid.x_bit0 + grid.L_bb0
    p_last = _floored(grid, state.p_col[-1], _p_static_bb(grid, grid.col_x[-1]))
    return _p_static_bb(grid, x_bottom) + p_last


def _column_flows(grid: DownholeGrid, q_col, p_bb, p_col, dt):
    """New flows at the column's faces (the top face of each column cell, up-positive) from
    the exerted deviations of the bit cell ``p_bb`` and the column ``p_col``: the momentum
    balance of the open hole with implicit Herschel-Bulkley pipe friction on the hole radius
    (deviations are taken from the column's own static profile, so gravity cancels)."""
    above = jnp.concatenate([p_bb[None], p_col[:-1]])
    u_old = q_col / grid.A_w
    u_star = u_old + dt * (p_col - above) / (grid.rho_bb * grid.col_dx)
    c = dt * grid.perim_w / (grid.rho_bb * grid.A_w)
    u_new, _ = implicit_friction_update(u_star, u_old, c, grid.tab_bb)
    return u_new * grid.A_w


def downhole_step(state: DownholeState, v_top, grid: DownholeGrid, dt: float, p_top_dev=None):
    """Advance the string and the mud by ``dt`` with the string top moving at ``v_top``.

    ``p_top_dev``: the annulus-top pressure's deviation from ``grid.p_top`` over the step (the
    MPD manifold, :mod:`jaxtrip.model.mpd`); None (default) = the constant top, bit for bit.

    Returns ``(new_state, info)`` with ``info`` a dict of per-step diagnostics
    (``q_out_top``: annulus outflow at the top, ``q_bit``: flow through the float valve
    into the well, both m^3/s; ``p_abs_min``: the lowest absolute pressure in the mud at the
    start of the step, Pa; ``drag_annulus`` / ``drag_bore``: the mud's shear on the string
    below its top node, N, up-positive).
    """
    n_p = grid.node_mass.shape[0] - 1
    n_faces = grid.face_len.shape[0]
    v_old = state.v
    m = grid.node_mass
    ell = grid.face_len
    zero1 = jnp.zeros((1,), v_old.dtype)
    # exerted pressures (vapour floor) of the old state
    p_a, p_i, p_bb, p_col, p_abs_min = _exerted(grid, state)
    # 1) string predictor: tension, gravity and the BHA pressure force (no mud shear yet)
    f_bha = _bha_pressure_force(grid, p_bb, p_i[-1], p_a[n_p], state.bit_rise)
    force = (jnp.concatenate([zero1, state.tension]) - jnp.concatenate([state.tension, zero1])
             - grid.node_weight)
    force = _set_last(force, force[-1] + f_bha)
    if grid.sections is not None:
        force = force + _shoulder_forces(grid, p_a, p_i, state.bit_rise, bore_level(state, grid))
    v_star = _set_first(v_old + dt * force / m, v_top)
    vp_star = _faces_from_nodes(v_star, n_faces)
    vp_old = _faces_from_nodes(v_old, n_faces)

    # 2) annulus flows: Poiseuille part x = u - alpha v_p with implicit HB friction
    top = zero1 if p_top_dev is None else jnp.reshape(p_top_dev, (1,)).astype(zero1.dtype)
    p_above = jnp.concatenate([top, p_a])                    # top boundary: p' = 0 (or the manifold's)
    p_below = jnp.concatenate([p_a, p_bb[None]])
    u_old = state.q_a / grid.A_a
    x_old = u_old - grid.alpha_a * vp_old
    u_star = u_old + dt * (p_below - p_above) / (grid.rho_a * ell)
    x_star = u_star - grid.alpha_a * vp_star
    # velocity change of x per Pa of wall stress: the mud's own (both walls) plus the pipe's
    # reaction on its share of node mass, so a stuck plug stays stuck
    c_mud = dt * grid.perim_a / (grid.rho_a * grid.A_a)
    shear_p = dt * grid.share_a * grid.perim_a * ell          # pipe's impulse per Pa, m^2*s
    c_a = c_mud + grid.alpha_a * shear_p / grid.face_mass
    x_new, tau_p = implicit_friction_update(x_star, x_old, c_a, grid.tab_a)
    q_a = (u_star - c_mud * tau_p) * grid.A_a
    imp_a = shear_p * tau_p                                  # Poiseuille share on the pipe, N*s
    # annular Couette shear on the pipe, viscous, implicit with the secant coefficient of the
    # old speed (the yield is carried by the Poiseuille part)
    log_s = 0.5 * jnp.log(vp_old * vp_old + V_SECANT * V_SECANT)
    eta_c = grid.couette_k * jnp.exp((grid.n_hb - 1.0) * log_s)
    drag_c = dt * grid.perim_o * ell * eta_c                 # N*s per m/s

    # 3) bore flows relative to the pipe, pipe-frame inertia, implicit HB friction
    a_pipe = (vp_star - vp_old) / dt
    p_surf = _surface_deviation(grid, state.cavity, state.top_rise)
    x_bit = grid.x_bit0 - state.bit_rise
    mismatch = _p_static_bb(grid, x_bit) - _p_static_bore(grid, x_bit)
    pi_above = jnp.concatenate([p_surf[None], p_i])
    pi_below = jnp.concatenate([p_i, (p_bb + mismatch)[None]])
    w_old = state.q_i / grid.A_i
    w_star = w_old + dt * ((pi_below - pi_above) / (grid.rho_i * ell) - a_pipe)
    c_mud_i = dt * grid.perim_i / (grid.rho_i * grid.A_i)
    c_i = c_mud_i + dt * grid.perim_i * ell / grid.face_mass
    _, tau_i = implicit_friction_update(w_star, w_old, c_i, grid.tab_i)
    # a closed top is a wall unless a cavity is there to fill: no shear where the mud is held
    walled = (grid.bore_top != "open") & (state.cavity <= 0.0) & (w_star[0] > 0.0)
    if grid.bore_top == "closed_linear":
        walled = jnp.asarray(True)
    tau_i = _set_first(tau_i, jnp.where(walled, 0.0, tau_i[0]))
    imp_i = dt * grid.perim_i * ell * tau_i                  # on the pipe

    # 4) pipe velocity: add the shear impulses (action = reaction), Coulomb wall friction
    v_new = ((v_star + _nodes_from_faces(imp_a + imp_i, n_p + 1) / m)
             / (1.0 + _nodes_from_faces(drag_c, n_p + 1) / m))
    slip = jnp.maximum(jnp.abs(v_new) - dt * grid.mu_w * grid.node_normal / m, 0.0)
    v_new = _set_first(jnp.sign(v_new) * slip, v_top)
    vp_new = _faces_from_nodes(v_new, n_faces)

    # bore flow relative to the final pipe velocity (the mud's momentum changed by its shear)
    w_new = w_star - c_mud_i * tau_i + vp_star - vp_new
    # bit nozzle loss (implicit quadratic) and float valve: only downward (negative) flow
    a_o = dt * grid.orifice_k / (grid.rho_i * ell[-1])
    # root of a_o w|w| + w = wb, written 2 wb / (1 + sqrt(1 + 4 a_o |wb|)): the textbook
    # (sqrt(1 + 4 a_o |wb|) - 1) / (2 a_o) cancels in float32 (4 a_o |wb| ~ 1e-3 here) and
    # quantised the bit flow to 2e-4 of itself, which rang the below-bit volume
    wb = w_new[-1]
    wb = jnp.minimum(2.0 * wb / (1.0 + jnp.sqrt(1.0 + 4.0 * a_o * jnp.abs(wb))), 0.0)
    w_new = _set_last(w_new, wb)
    # top face: a closed top passes upward flow only to refill its cavity
    w0 = w_new[0]
    if grid.bore_top == "closed":
        w0 = jnp.minimum(w0, state.cavity / (dt * _bore_top_area(grid)))
    elif grid.bore_top == "closed_linear":
        w0 = jnp.zeros_like(w0)
    w_new = _set_first(w_new, w0)
    q_i = w_new * grid.A_i
    cavity = jnp.maximum(state.cavity - dt * q_i[0], 0.0)   # an open, full top spills

    # 5) tensions and pressures from the new velocities and flows
    tension = state.tension + dt * grid.stiffness * (v_new[:-1] - v_new[1:])
    # the BHA shoulder moving up displaces (A_bit - A_o) v of the shoulder cell
    if grid.sections is None:
        sweep = jnp.zeros_like(state.p_a).at[n_p].set((grid.A_bit - grid.A_o) * v_new[-1])
        V_i_cell = grid.A_i * grid.cell_len
    else:   # every outer step of the schematic's string displaces its own annulus cell
        sec = grid.sections
        sweep = (sec.sh_dA_o * (sec.sh_node_w @ v_new)) @ sec.sh_cell
        V_i_cell = sec.V_i_cell
    p_a_new = state.p_a + dt * grid.beta_a / grid.V_a_cell * (q_a[1:] - q_a[:-1] + sweep)
    p_i_new = state.p_i + dt * (grid.beta_i / V_i_cell * (q_i[1:] - q_i[:-1])
                                + grid.rho_i * grid.g_axial * 0.5 * (vp_new[1:] + vp_new[:-1]))
    v_bit = v_new[-1]
    bit_rise = state.bit_rise + dt * v_bit
    V_bb = grid.V_bb0 + grid.A_bit * 0.5 * (state.bit_rise + bit_rise)
    if state.p_col.shape[0]:    # the column below: flows from the old pressures, then its cells
        q_col = _column_flows(grid, state.q_col, p_bb, p_col, dt)
        q_below = jnp.concatenate([q_col[1:], jnp.zeros_like(q_col[:1])])     # the well bottom: a wall
        p_col_new = state.p_col + dt * grid.beta_bb / grid.col_V * (q_below - q_col)
        p_bb_new = state.p_bb + dt * grid.beta_bb / V_bb * (-q_a[-1] - q_i[-1] - grid.A_bit * v_bit + q_col[0])
    else:
        q_col, p_col_new = state.q_col, state.p_col
        p_bb_new = state.p_bb + dt * grid.beta_bb / V_bb * (-q_a[-1] - q_i[-1] - grid.A_bit * v_bit)
    top_rise = state.top_rise + dt * v_top
    new = DownholeState(tension=tension, v=v_new, top_rise=top_rise,
                        bit_rise=bit_rise, p_a=p_a_new, q_a=q_a, p_i=p_i_new, q_i=q_i, p_bb=p_bb_new,
                        cavity=cavity, p_col=p_col_new, q_col=q_col)
    # mud shear on the string below its top node (up-positive, N): the drag the hook feels
    drag_annulus = (jnp.sum(imp_a[1:]) - jnp.sum((drag_c * vp_new)[1:])) / dt
    info = {"q_out_top": q_a[0], "q_bit": -q_i[-1], "p_abs_min": p_abs_min,
            "drag_annulus": drag_annulus, "drag_bore": jnp.sum(imp_i[1:]) / dt}
    return new, info
