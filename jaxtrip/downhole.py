"""Drill string and well hydraulics (thesis ch. 3, eqs. 3.1-3.8), one explicit step.

Geometry and conventions
------------------------
* Depth ``x`` is measured down the well from the annulus top (mud level, x = 0); the string
  top is at x = 0 at t = 0 and the bit at ``x_bit0 = L_d``; the well bottom at
  ``L_d + L_bb``. Velocities and flows are **up-positive** (the thesis's heave convention).
* Vertical well by default (theta_d = 0); with an inclination, gravity acts with g cos(theta)
  along the hole and the string carries Coulomb wall friction mu_w * (buoyed weight) * sin(theta).
* The BHA (length L_BHA, mass m_BHA) is the bottom part of L_d and is one rigid body; the
  drill pipe above it is an elastic rod (3.1-3.2) with ``n_p = n_cells - round(L_BHA/dx)``
  cells. The thesis gives no BHA geometry: its steel volume follows from its mass,
  m_BHA / rho_p (1.54 m^3, i.e. 7" collars around the 4.28" bore in the 8 1/2" hole), so its
  buoyancy is right; the annulus around it is narrower, and the mud pressure acts on the
  shoulder at its top and on the full bit face.

State (staggered, semi-implicit "symplectic" Euler)
--------------------------------------------------
* string: true axial wall tension per pipe cell ``tension`` (N), velocity per node ``v``
  (node 0 = top, driven by the travelling block; node n_p = BHA);
* annulus (Eulerian, fixed to the well): pressure deviation ``p_a`` per cell and volume flow
  ``q_a`` per face (face 0 = outlet at the top, face n = into the below-bit volume);
* pipe bore (Lagrangian, fixed to the pipe): pressure deviation ``p_i`` per cell and flow
  relative to the pipe ``q_i`` per face (face 0 = top: closed by default; face n = bit float
  valve, a non-return valve (3.3) that only passes pipe -> well flow);
* below-bit volume: one pressure deviation ``p_bb`` (bulk modulus beta_bb), volume
  ``A_w L_bb + A_outer * bit_rise`` (grows as the bit rises).

Pressures are stored as deviations from the static (hydrostatic) profile of each region,
so hydrostatics is exact by construction and float32 keeps ~1 Pa resolution at 170 bar.

Physics choices (see README "Modelling choices")
------------------------------------------------
* Wall friction: exact steady laminar Herschel-Bulkley laws (:mod:`jaxtrip.rheology`),
  annulus as a slot with the moving pipe wall (Poiseuille on u - v_p/2 plus viscous Couette
  on the pipe); the string's drag is the same wall shear seen from the pipe (action and
  reaction: every friction impulse removed from the mud is given to the pipe).
* Forces on the string are true-wall-tension forces: gravity in air, wall shear, the bit
  pressure force (p_bb - p_atm) A_outer - (p_i - p_atm) A_d, and at the top the bore
  pressure on the closed top (it reduces the hook load). Buoyancy follows from these
  (a straight pipe has no axial pressure force on its sides) and is tested.
* The pipe-expansion coupling terms of (3.5) and (3.7) are dropped: the thesis's beta are
  *effective* bulk moduli that already lump wall compliance, and the cross term (annulus
  area changing with bore pressure) is about 1e-13 m^2/Pa against A/beta ~ 1e-11 m^2/Pa.
* The mud inside the pipe moving with the pipe feels the pipe's acceleration (pipe frame).
* The pipe moves through the Eulerian annulus by at most a stand (30 m): annulus face k is
  coupled to the pipe node at the same initial depth (node k, or the BHA below the pipe).
"""
from __future__ import annotations

import math

import jax.numpy as jnp

from .params import WellParams
from .pytree import pytree_dataclass, static_field
from .rheology import V_SECANT, HBTable, hb_table, implicit_friction_update

__all__ = ["DownholeGrid", "DownholeState", "make_grid", "static_state", "hook_load",
           "bottom_hole_pressure", "downhole_step", "check_cfl", "grid_sizes", "wave_speeds"]


def grid_sizes(well_L_d: float, well_L_bha: float, n_cells: int) -> tuple[int, int]:
    """(hydraulic cells n, elastic pipe cells n_p) for a grid of ``n_cells`` over L_d."""
    dx = well_L_d / n_cells
    n_bha = max(1, int(round(well_L_bha / dx)))
    n_p = n_cells - n_bha
    if n_p < 2:
        raise ValueError(f"sim.n_cells = {n_cells} leaves {n_p} pipe cells above the BHA; use more cells")
    return n_cells, n_p


def wave_speeds(well: WellParams) -> dict[str, float]:
    """Axial wave speed in the steel and pressure wave speeds in the mud (m/s)."""
    return {
        "steel": math.sqrt(well.E / well.rho_p),
        "annulus": math.sqrt(well.beta_a / well.rho_a),
        "bore": math.sqrt(well.beta_d / well.rho_d),
        "below_bit": math.sqrt(well.beta_bb / well.rho_bb),
    }


def check_cfl(well: WellParams, n_cells: int, dt: float, courant_max: float = 0.9) -> None:
    """Refuse a time step the explicit wave scheme cannot run stably (ValueError naming sim.dt).

    Symplectic Euler on the staggered wave equations is stable for c dt / dx <= 1; the
    half-length end faces and the below-bit volume reduce that, so 0.9 is required here.
    """
    n, n_p = grid_sizes(float(well.L_d), float(well.L_bha), n_cells)
    dx = float(well.L_d) / n
    dx_p = (float(well.L_d) - float(well.L_bha)) / n_p
    speeds = wave_speeds(well)
    checks = [("steel", speeds["steel"], dx_p), ("annulus mud", speeds["annulus"], dx),
              ("bore mud", speeds["bore"], dx)]
    for name, c, h in checks:
        courant = c * dt / h
        if courant > courant_max:
            dt_ok = courant_max * h / c
            raise ValueError(
                f"sim.dt = {dt:g} s is unstable with sim.n_cells = {n_cells}: the {name} wave "
                f"(c = {c:.0f} m/s, cell {h:.1f} m) has Courant number {courant:.2f} > {courant_max}; "
                f"use sim.dt <= {dt_ok:.4g} s or fewer cells")
    # below-bit volume between the two half faces (LC oscillator)
    A_a = float(well.A_annulus)
    V_bb = float(well.A_w) * float(well.L_bb)
    k_bb = well.beta_bb / V_bb * (A_a / (well.rho_a * 0.5 * dx) + well.A_d / (well.rho_d * 0.5 * dx))
    if math.sqrt(k_bb) * dt > 1.8:
        raise ValueError(
            f"sim.dt = {dt:g} s is unstable for the below-bit volume (well.L_bb = {well.L_bb:g} m, "
            f"natural frequency {math.sqrt(k_bb):.0f} rad/s); use sim.dt <= {1.8 / math.sqrt(k_bb):.4g} s")


@pytree_dataclass
class DownholeGrid:
    """Precomputed geometry, masses, static profiles and friction tables of one well."""

    # string
    node_mass: jnp.ndarray        # (n_p+1,) kg; node 0 = half top cell (carried by the hook)
    node_weight: jnp.ndarray      # (n_p+1,) N, gravity along the hole (g cos theta)
    node_normal: jnp.ndarray      # (n_p+1,) N, normal force for Coulomb wall friction
    stiffness: jnp.ndarray        # EA/dx_p, N/m
    face_len: jnp.ndarray         # (n+1,) m: friction length (and inertance length) per face
    face_mass: jnp.ndarray        # (n+1,) kg: share of the string node mass each face's shear acts on
    # geometry
    dx: jnp.ndarray
    A_a_cell: jnp.ndarray         # (n,) annulus area per cell, m^2 (narrower around the BHA)
    A_a: jnp.ndarray              # (n+1,) annulus area per face, m^2
    A_i: jnp.ndarray
    A_o: jnp.ndarray              # pipe outer area
    A_bit: jnp.ndarray            # BHA outer area = bit face area
    A_w: jnp.ndarray
    perim_a: jnp.ndarray          # (n+1,) both annulus walls, m
    width_a: jnp.ndarray          # (n+1,) slot width pi (r_w + r_o), m
    gap_a: jnp.ndarray            # (n+1,) slot gap r_w - r_o, m
    perim_i: jnp.ndarray          # bore wall, m
    x_shoulder0: jnp.ndarray      # depth of the BHA top at t = 0
    # mud
    rho_a: jnp.ndarray
    rho_i: jnp.ndarray
    rho_bb: jnp.ndarray
    beta_a: jnp.ndarray
    beta_i: jnp.ndarray
    beta_bb: jnp.ndarray
    K_hb: jnp.ndarray
    n_hb: jnp.ndarray
    couette_k: jnp.ndarray        # (n+1,) K / gap^n: Couette shear K (v/gap)^n = couette_k v^n
    tab_a: HBTable
    tab_i: HBTable
    orifice_k: jnp.ndarray        # Pa/(m/s)^2 on bore velocity: rho/2 (A_i/(C_d A_tfa))^2
    # statics
    g_axial: jnp.ndarray          # g cos(theta)
    x_bit0: jnp.ndarray
    V_bb0: jnp.ndarray
    p_top: jnp.ndarray            # absolute annulus-top pressure, Pa
    p_atm: jnp.ndarray
    p_bb_static_bit0: jnp.ndarray  # absolute pressure at the initial bit depth
    L_bb0: jnp.ndarray
    mu_w: jnp.ndarray
    p_vap: jnp.ndarray
    pipe_top_open: bool = static_field(False)
    bore_cavitation: bool = static_field(False)


@pytree_dataclass
class DownholeState:
    """Dynamic state of the string and the mud (see module docstring for layout)."""

    tension: jnp.ndarray   # (n_p,) N
    v: jnp.ndarray         # (n_p+1,) m/s, up-positive
    top_rise: jnp.ndarray  # m, displacement of the string top (up)
    bit_rise: jnp.ndarray  # m, displacement of the bit (up)
    p_a: jnp.ndarray       # (n,) Pa deviation
    q_a: jnp.ndarray       # (n+1,) m^3/s up-positive
    p_i: jnp.ndarray       # (n,) Pa deviation
    q_i: jnp.ndarray       # (n+1,) m^3/s relative to the pipe, up-positive
    p_bb: jnp.ndarray      # Pa deviation below the bit
    cavity: jnp.ndarray    # m^3 of vapour cavity under the closed pipe top (>= 0)


def make_grid(well: WellParams, n_cells: int, dtype=jnp.float32) -> DownholeGrid:
    """Build the grid of ``n_cells`` hydraulic cells over L_d (traced-parameter safe)."""
    n, n_p = grid_sizes(_static_float(well.L_d, 1600.0), _static_float(well.L_bha, 100.0), n_cells)
    f = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    L_d, L_bha = f(well.L_d), f(well.L_bha)
    dx = L_d / n
    dx_p = (L_d - L_bha) / n_p
    cos_t, sin_t = jnp.cos(f(well.theta_d)), jnp.sin(f(well.theta_d))
    g = f(well.g)
    A_i = f(well.A_d)
    A_s = f(well.lambda_d) / f(well.rho_p)
    A_o = A_i + A_s
    A_w = f(well.A_w)
    lam = f(well.lambda_d)
    m_bha = f(well.m_bha)
    A_bit = A_i + m_bha / (f(well.rho_p) * L_bha)
    r_w, r_i = jnp.sqrt(A_w / jnp.pi), jnp.sqrt(A_i / jnp.pi)
    face_idx = jnp.arange(n + 1)
    cell_idx = jnp.arange(n)
    A_o_cell = jnp.where(cell_idx < n_p, A_o, A_bit)
    A_o_face = jnp.where(face_idx <= n_p, A_o, A_bit)      # the shoulder face counts as pipe
    r_o_face = jnp.sqrt(A_o_face / jnp.pi)
    idx = jnp.arange(n_p + 1)
    node_mass = jnp.where(idx == 0, 0.5 * lam * dx_p, lam * dx_p)
    node_mass = jnp.where(idx == n_p, m_bha + 0.5 * lam * dx_p, node_mass)
    rho_a = f(well.rho_a)
    node_weight = node_mass * g * cos_t
    # buoyed weight per node (pipe steel only, BHA as steel), for the normal force
    buoy = jnp.where(idx == 0, 0.5 * dx_p, dx_p) * rho_a * A_s
    buoy = jnp.where(idx == n_p, rho_a * (m_bha / f(well.rho_p) + 0.5 * A_s * dx_p), buoy)
    # gravity along the hole; the BHA node carries its own weight
    node_normal = jnp.maximum(node_mass - buoy, 0.0) * g * sin_t
    face_len = jnp.where((face_idx == 0) | (face_idx == n), 0.5 * dx, dx)
    # each node carries one annulus and one bore face (the BHA: n - n_p + 1 of each); the
    # implicit shear coupling of a face sees its share of the node mass; the top node is
    # driven by the hoist (infinite mass)
    n_faces_bha = n - n_p + 1
    face_mass = jnp.where(face_idx < n_p, lam * dx_p / 2.0,
                          (m_bha + 0.5 * lam * dx_p) / (2.0 * n_faces_bha))
    face_mass = jnp.where(face_idx == 0, 1e30, face_mass)
    tau_0, K, n_hb = f(well.tau_0), f(well.K_hb), f(well.n_hb)
    tab_a = hb_table("slot", r_w - r_o_face, tau_0, K, n_hb, dtype)
    tab_i = hb_table("pipe", r_i, tau_0, K, n_hb, dtype)
    rho_i = f(well.rho_d)
    orifice_k = 0.5 * rho_i * (A_i / (f(well.C_d) * f(well.A_tfa))) ** 2
    p_atm = f(well.p_atm)
    p_top = p_atm + f(well.p_choke)
    x_bit0 = L_d
    return DownholeGrid(
        node_mass=node_mass, node_weight=node_weight, node_normal=node_normal,
        stiffness=f(well.E) * A_s / dx_p, face_len=face_len, face_mass=face_mass,
        dx=dx, A_a_cell=A_w - A_o_cell, A_a=A_w - A_o_face, A_i=A_i, A_o=A_o, A_bit=A_bit, A_w=A_w,
        perim_a=2.0 * jnp.pi * (r_w + r_o_face), width_a=jnp.pi * (r_w + r_o_face),
        gap_a=r_w - r_o_face, perim_i=2.0 * jnp.pi * r_i, x_shoulder0=L_d - L_bha,
        rho_a=rho_a, rho_i=rho_i, rho_bb=f(well.rho_bb),
        beta_a=f(well.beta_a), beta_i=f(well.beta_d), beta_bb=f(well.beta_bb),
        K_hb=K, n_hb=n_hb, couette_k=K * jnp.exp(-n_hb * jnp.log(r_w - r_o_face)), tab_a=tab_a, tab_i=tab_i, orifice_k=orifice_k,
        g_axial=g * cos_t, x_bit0=x_bit0, V_bb0=A_w * f(well.L_bb), p_top=p_top, p_atm=p_atm,
        p_bb_static_bit0=p_top + rho_a * g * cos_t * x_bit0, L_bb0=f(well.L_bb),
        mu_w=f(well.mu_w), p_vap=f(well.p_vap), pipe_top_open=bool(well.pipe_top_open),
        bore_cavitation=bool(well.bore_cavitation))


def _static_float(x, fallback: float) -> float:
    """Concrete float of a (possibly traced) scalar; structural sizes must not be traced."""
    try:
        return float(x)
    except Exception:  # traced: structure must come from the default geometry
        return fallback


# ---------------------------------------------------------------- node <-> face maps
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


# ---------------------------------------------------------------- static profiles
def _p_static_annulus(grid, x):
    """Static absolute pressure in the annulus at depth x."""
    return grid.p_top + grid.rho_a * grid.g_axial * x


def _p_static_bb(grid, x):
    """Static absolute pressure in the below-bit region at depth x."""
    return grid.p_bb_static_bit0 + grid.rho_bb * grid.g_axial * (x - grid.x_bit0)


def _p_static_bore(grid, x):
    """Static absolute pressure in the pipe bore at depth x (continuous with the bit at rest)."""
    return grid.p_bb_static_bit0 + grid.rho_i * grid.g_axial * (x - grid.x_bit0)


def _bha_pressure_force(grid, p_bb, p_i_bottom, p_a_shoulder, bit_rise):
    """Upward pressure force on the BHA (N), all pressures gauge (the string top is in air):
    below-bit pressure on the full bit face, minus the bore pressure on the bore area, minus
    the annulus pressure on the shoulder at the BHA top."""
    x_bit = grid.x_bit0 - bit_rise
    x_sh = grid.x_shoulder0 - bit_rise
    p_face = _p_static_bb(grid, x_bit) + p_bb
    p_bore = _p_static_bore(grid, x_bit) + p_i_bottom
    p_sh = _p_static_annulus(grid, x_sh) + p_a_shoulder
    return ((p_face - grid.p_atm) * grid.A_bit - (p_bore - grid.p_atm) * grid.A_i
            - (p_sh - grid.p_atm) * (grid.A_bit - grid.A_o))


def _shoulder_deviation(grid, p_a):
    n_p = grid.node_mass.shape[0] - 1
    return 0.5 * (p_a[n_p - 1] + p_a[n_p])


def _cap_force(grid, p_i_top, top_rise):
    """Upward force of the bore pressure on the closed pipe top (N); zero if the top is open."""
    if grid.pipe_top_open:
        return jnp.zeros_like(p_i_top)
    p_abs = _p_static_bore(grid, -top_rise) + p_i_top
    return (p_abs - grid.p_atm) * grid.A_i


def static_state(grid: DownholeGrid) -> DownholeState:
    """Exact discrete static equilibrium: no flow, hydrostatic mud, string hanging still."""
    dtype = grid.node_mass.dtype
    n = grid.face_len.shape[0] - 1
    n_p = grid.node_mass.shape[0] - 1
    z = jnp.zeros((), dtype)
    f_bit = _bha_pressure_force(grid, z, z, z, z)
    # node balance T_{j-1} = T_j + W_j, with the BHA: T_{n_p-1} = W_bha - f_bit
    below = _set_last(grid.node_weight[1:], grid.node_weight[-1] - f_bit)
    tension = jnp.cumsum(below[::-1])[::-1]
    return DownholeState(tension=tension, v=jnp.zeros(n_p + 1, dtype), top_rise=z, bit_rise=z,
                         p_a=jnp.zeros(n, dtype), q_a=jnp.zeros(n + 1, dtype),
                         p_i=jnp.zeros(n, dtype), q_i=jnp.zeros(n + 1, dtype), p_bb=z, cavity=z)


def hook_load(state: DownholeState, grid: DownholeGrid):
    """Force the string exerts on the hook (N, down-positive): top-cell tension plus the
    weight of the top half cell minus the bore pressure on the closed top."""
    return (state.tension[0] + grid.node_weight[0]
            - _cap_force(grid, state.p_i[0], state.top_rise))


def bottom_hole_pressure(state: DownholeState, grid: DownholeGrid):
    """Absolute pressure at the well bottom (Pa)."""
    x_bottom = grid.x_bit0 + grid.L_bb0
    return _p_static_bb(grid, x_bottom) + state.p_bb


def downhole_step(state: DownholeState, v_top, grid: DownholeGrid, dt: float):
    """Advance the string and the mud by ``dt`` with the string top moving at ``v_top``.

    Returns ``(new_state, info)`` with ``info`` a dict of per-step diagnostics
    (``q_out_top``: annulus outflow at the top, ``q_bit``: flow through the float valve
    into the well, both m^3/s).
    """
    n_p = grid.node_mass.shape[0] - 1
    n_faces = grid.face_len.shape[0]
    v_old = state.v
    m = grid.node_mass
    ell = grid.face_len
    zero1 = jnp.zeros((1,), v_old.dtype)
    # 1) string predictor: tension, gravity and the BHA pressure force (no mud shear yet)
    f_bha = _bha_pressure_force(grid, state.p_bb, state.p_i[-1],
                                _shoulder_deviation(grid, state.p_a), state.bit_rise)
    force = (jnp.concatenate([zero1, state.tension]) - jnp.concatenate([state.tension, zero1])
             - grid.node_weight)
    force = _set_last(force, force[-1] + f_bha)
    v_star = _set_first(v_old + dt * force / m, v_top)
    vp_star = _faces_from_nodes(v_star, n_faces)
    vp_old = _faces_from_nodes(v_old, n_faces)

    # 2) annulus flows: Poiseuille part x = u - v_p/2 with implicit HB friction
    p_a = state.p_a
    p_above = jnp.concatenate([zero1, p_a])                  # top boundary: p' = 0
    p_below = jnp.concatenate([p_a, state.p_bb[None]])
    u_old = state.q_a / grid.A_a
    x_old = u_old - 0.5 * vp_old
    x_star = u_old + dt * (p_below - p_above) / (grid.rho_a * ell) - 0.5 * vp_star
    # velocity change of x per Pa of wall stress: the mud's own (both walls) plus the pipe's
    # reaction on its share of node mass (x = u - v_p/2), so a stuck plug stays stuck
    c_mud = dt * grid.perim_a / (grid.rho_a * grid.A_a)
    c_a = c_mud + 0.5 * dt * grid.width_a * ell / grid.face_mass
    x_new, tau_p = implicit_friction_update(x_star, x_old, c_a, grid.tab_a)
    q_a = (u_old + dt * (p_below - p_above) / (grid.rho_a * ell) - c_mud * tau_p) * grid.A_a
    imp_a = dt * grid.width_a * ell * tau_p                  # Poiseuille share on the pipe, N*s
    # Couette increment on the pipe, viscous only (the yield is carried by the Poiseuille
    # part): drag coefficient from the secant viscosity at the old speed, applied implicitly
    # K (s/h)^n / s with the speed floored smoothly (bounded secant, see rheology)
    log_s = 0.5 * jnp.log(vp_old * vp_old + V_SECANT * V_SECANT)
    eta_c = grid.couette_k * jnp.exp((grid.n_hb - 1.0) * log_s)
    drag_c = dt * grid.width_a * ell * eta_c                 # N*s per m/s

    # 3) bore flows relative to the pipe, pipe-frame inertia, implicit HB friction
    p_i = state.p_i
    a_pipe = (vp_star - vp_old) / dt
    if grid.pipe_top_open:
        p_top_i = (grid.rho_i * grid.g_axial * state.top_rise)[None]   # atmosphere at the risen top
    else:
        p_top_i = p_i[:1]                                              # unused: face 0 closed
    x_bit = grid.x_bit0 - state.bit_rise
    mismatch = _p_static_bb(grid, x_bit) - _p_static_bore(grid, x_bit)
    pi_above = jnp.concatenate([p_top_i, p_i])
    pi_below = jnp.concatenate([p_i, (state.p_bb + mismatch)[None]])
    w_old = state.q_i / grid.A_i
    w_star = w_old + dt * ((pi_below - pi_above) / (grid.rho_i * ell) - a_pipe)
    c_mud_i = dt * grid.perim_i / (grid.rho_i * grid.A_i)
    c_i = c_mud_i + dt * grid.perim_i * ell / grid.face_mass
    w_new, tau_i = implicit_friction_update(w_star, w_old, c_i, grid.tab_i)
    if not grid.pipe_top_open:
        tau_i = _set_first(tau_i, 0.0)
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
    wb = w_new[-1]
    wb = jnp.minimum(jnp.sign(wb) * (jnp.sqrt(1.0 + 4.0 * a_o * jnp.abs(wb)) - 1.0) / (2.0 * a_o), 0.0)
    w_new = _set_last(w_new, wb)
    if not grid.pipe_top_open:
        w_new = _set_first(w_new, 0.0)
    q_i = w_new * grid.A_i

    # 5) tensions and pressures from the new velocities and flows
    tension = state.tension + dt * grid.stiffness * (v_new[:-1] - v_new[1:])
    # the BHA shoulder moving up displaces (A_bit - A_o) v of the cell above it
    sweep = jnp.zeros_like(p_a).at[n_p - 1].set((grid.A_bit - grid.A_o) * v_new[-1])
    p_a = p_a + dt * grid.beta_a / (grid.A_a_cell * grid.dx) * (q_a[1:] - q_a[:-1] + sweep)
    p_i = p_i + dt * (grid.beta_i / (grid.A_i * grid.dx) * (q_i[1:] - q_i[:-1])
                      + grid.rho_i * grid.g_axial * 0.5 * (vp_new[1:] + vp_new[:-1]))
    cavity = state.cavity
    if grid.bore_cavitation and not grid.pipe_top_open:
        p_i, cavity = _cavity_at_top(grid, p_i, cavity, state.top_rise + dt * v_top)
    v_bit = v_new[-1]
    bit_rise = state.bit_rise + dt * v_bit
    V_bb = grid.V_bb0 + grid.A_bit * 0.5 * (state.bit_rise + bit_rise)
    p_bb = state.p_bb + dt * grid.beta_bb / V_bb * (-q_a[-1] - q_i[-1] - grid.A_bit * v_bit)
    new = DownholeState(tension=tension, v=v_new, top_rise=state.top_rise + dt * v_top,
                        bit_rise=bit_rise, p_a=p_a, q_a=q_a, p_i=p_i, q_i=q_i, p_bb=p_bb,
                        cavity=cavity)
    info = {"q_out_top": q_a[0], "q_bit": -q_i[-1]}
    return new, info


def _cavity_at_top(grid, p_i, cavity, top_rise):
    """A liquid column cannot hold tension: if the closed top's absolute pressure would fall
    below the vapour pressure, a cavity of the missing volume opens instead. The free
    surface is lumped into the top cell: its pressure is the vapour pressure minus the head
    of the missing liquid column (cavity / A_d), so the column below sees the lost head; an
    existing cavity closes before the liquid recompresses."""
    compliance = grid.A_i * grid.dx / grid.beta_i          # m^3/Pa of the top cell
    p_floor = grid.p_vap - _p_static_bore(grid, -top_rise)  # deviation at vapour pressure
    head = grid.rho_i * grid.g_axial / grid.A_i             # Pa per m^3 of cavity
    # liquid volume deficit relative to the floor with the current cavity's head removed
    deficit = cavity + (p_floor - cavity * head - p_i[0]) * compliance
    cavity_new = jnp.maximum(deficit, 0.0) / (1.0 + head * compliance)
    p0 = jnp.where(deficit > 0.0, p_floor - cavity_new * head, p_floor - deficit / compliance)
    return _set_first(p_i, p0), cavity_new
