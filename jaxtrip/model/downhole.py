"""Drill string and well hydraulics (thesis ch. 3, eqs. 3.1-3.8), one explicit step.

Geometry and conventions
------------------------
* Depth ``x`` is measured down the well from the annulus top (mud level, x = 0); the string
  top is at x = 0 at t = 0 and the bit at ``x_bit0 = L_d``; the well bottom at
  ``L_d + L_bb``. Velocities and flows are **up-positive** (the thesis's heave convention).
* Vertical well by default (theta_d = 0); with an inclination, gravity acts with g cos(theta)
  along the hole and the string carries Coulomb wall friction mu_w * (buoyed weight) * sin(theta).
* The BHA (length L_BHA, mass m_BHA) is the bottom part of L_d and is one rigid body; the
  drill pipe above it is an elastic rod (3.1-3.2). The thesis gives no BHA geometry: its steel
  volume follows from its mass, m_BHA / rho_p (1.54 m^3, i.e. 7" collars around the 4.28"
  bore in the 8 1/2" hole), so its buoyancy is right; the annulus around it is narrower, and
  the mud pressure acts on the shoulder at its top and on the full bit face.

Two-zone grid (static counts, traced lengths)
---------------------------------------------
``n_cells`` hydraulic cells: ``n_p`` pipe cells of length dx_p = (L_d - L_BHA)/(n_p + 1/2),
one *shoulder cell* centred on the BHA top (half pipe annulus, half BHA annulus), and
``n_b = sim.n_bha_cells`` BHA cells of dx_b = L_BHA/(n_b + 1/2). Every momentum face then
lies wholly in one zone, so each zone's friction acts over exactly its own length, and L_d,
L_BHA stay sweepable and differentiable with the counts static. The elastic pipe has n_p
cells over L_d - L_BHA; face k is coupled to string node k (faces at and below the shoulder
to the BHA).

Casing above a shoe (optional, static ``well.casing``)
-----------------------------------------------------
Above ``well.shoe_depth`` the annulus' outer wall is the casing, r_c = sqrt(A_c / pi): a third
section (area A_c - A_o, perimeter 2 pi (r_c + r_o), its concentric factors and friction
table) selected per face with ``where``, so the shoe depth stays a traced leaf on the same grid
at the same per-step cost. A face is cased when the middle of its momentum length lies above
the shoe (friction and inertance see the shoe at the nearest cell centre, at most dx_p/2
away); cell volumes are exact. The shoe is capped at the BHA top (the config refuses deeper).
It keeps ``beta_a`` (the casing wall's compliance lumped in it like the hole's). Without a
casing none of this is traced: the two-zone grid above, bit for bit.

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
* below-bit volume: one pressure deviation ``p_bb`` (bulk modulus beta_bb), volume
  ``A_w L_bb + A_bit * bit_rise`` (grows as the bit rises).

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

Physics choices (see README "Modelling choices")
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

import math

import jax.numpy as jnp

from .params import WellParams
from .pytree import pytree_dataclass, static_field
from .params import SimParams
from .rheology import (V_SECANT, HBTable, concentric_factors, hb_table, implicit_friction_update,
                        select_faces)

__all__ = ["DownholeGrid", "DownholeState", "make_grid", "static_state", "hook_load",
           "bottom_hole_pressure", "downhole_step", "check_cfl", "grid_sizes", "wave_speeds",
           "bore_top_pressure", "bore_level"]

_N_BHA_DEFAULT = SimParams.__dataclass_fields__["n_bha_cells"].default


def grid_sizes(n_cells: int, n_bha_cells: int) -> tuple[int, int, int]:
    """(hydraulic cells n, pipe cells n_p above the shoulder cell, BHA cells n_b below it)."""
    n, n_b = int(n_cells), int(n_bha_cells)
    n_p = n - n_b - 1
    if n_b < 1:
        raise ValueError(f"sim.n_bha_cells = {n_bha_cells}: the BHA needs at least 1 cell")
    if n_p < 2:
        raise ValueError(f"sim.n_cells = {n_cells} leaves {n_p} pipe cells above the BHA "
                         f"(sim.n_bha_cells = {n_bha_cells}); use more cells")
    return n, n_p, n_b


def zone_lengths(L_d, L_bha, n_p: int, n_b: int):
    """(dx_p, dx_b): face spacing in the pipe and the BHA zone (the shoulder cell takes half of each)."""
    return (L_d - L_bha) / (n_p + 0.5), L_bha / (n_b + 0.5)


def wave_speeds(well: WellParams) -> dict[str, float]:
    """Axial wave speed in the steel and pressure wave speeds in the mud (m/s)."""
    return {
        "steel": math.sqrt(well.E / well.rho_p),
        "annulus": math.sqrt(well.beta_a / well.rho_a),
        "bore": math.sqrt(well.beta_d / well.rho_d),
        "below_bit": math.sqrt(well.beta_bb / well.rho_bb),
    }


def check_cfl(well: WellParams, n_cells: int, dt: float, courant_max: float = 0.9,
              n_bha_cells: int = _N_BHA_DEFAULT) -> None:
    """Refuse a time step the explicit wave scheme cannot run stably (ValueError naming sim.dt).

    Symplectic Euler on the staggered wave equations is stable for c dt / dx <= 1; the
    half-length end faces and the below-bit volume reduce that, so 0.9 is required here.
    Needs concrete parameter values (it runs at config time).
    """
    n, n_p, n_b = grid_sizes(n_cells, n_bha_cells)
    dx_p, dx_b = zone_lengths(float(well.L_d), float(well.L_bha), n_p, n_b)
    dx_s = (float(well.L_d) - float(well.L_bha)) / n_p
    speeds = wave_speeds(well)
    h_mud = min(dx_p, dx_b)
    checks = [("steel", speeds["steel"], dx_s), ("annulus mud", speeds["annulus"], h_mud),
              ("bore mud", speeds["bore"], h_mud)]
    for name, c, h in checks:
        courant = c * dt / h
        if courant > courant_max:
            dt_ok = courant_max * h / c
            raise ValueError(
                f"sim.dt = {dt:g} s is unstable with sim.n_cells = {n_cells}: the {name} wave "
                f"(c = {c:.0f} m/s, cell {h:.1f} m) has Courant number {courant:.2f} > {courant_max}; "
                f"use sim.dt <= {dt_ok:.4g} s or fewer cells")
    # below-bit volume between the two half faces (LC oscillator)
    A_bit = float(well.A_d) + float(well.m_bha) / (float(well.rho_p) * float(well.L_bha))
    A_ab = float(well.A_w) - A_bit
    V_bb = float(well.A_w) * float(well.L_bb)
    k_bb = well.beta_bb / V_bb * (A_ab / (well.rho_a * 0.5 * dx_b) + well.A_d / (well.rho_d * 0.5 * dx_b))
    if math.sqrt(k_bb) * dt > 1.8:
        raise ValueError(
            f"sim.dt = {dt:g} s is unstable for the below-bit volume (well.L_bb = {well.L_bb:g} m, "
            f"natural frequency {math.sqrt(k_bb):.0f} rad/s); use sim.dt <= {1.8 / math.sqrt(k_bb):.4g} s")


@pytree_dataclass
class DownholeGrid:
    """Precomputed geometry, masses, static profiles and friction laws of one well."""

    # string
    node_mass: jnp.ndarray        # (n_p+1,) kg; node 0 = half top cell (carried by the hook)
    node_weight: jnp.ndarray      # (n_p+1,) N, gravity along the hole (g cos theta)
    node_normal: jnp.ndarray      # (n_p+1,) N, normal force for Coulomb wall friction
    stiffness: jnp.ndarray        # EA/dx_s, N/m
    face_len: jnp.ndarray         # (n+1,) m: momentum (friction and inertance) length per face
    face_mass: jnp.ndarray        # (n+1,) kg: share of the string node mass each face's shear acts on
    # geometry
    cell_len: jnp.ndarray         # (n,) m
    x_cell: jnp.ndarray           # (n,) m, depth of the cell centres at t = 0
    p_stat_a: jnp.ndarray         # (n,) static absolute annulus pressure at the cell centres, Pa
    V_a_cell: jnp.ndarray         # (n,) annulus volume per cell, m^3
    A_a: jnp.ndarray              # (n+1,) annulus area per face, m^2
    A_i: jnp.ndarray
    A_o: jnp.ndarray              # pipe outer area
    A_bit: jnp.ndarray            # BHA outer area = bit face area
    A_w: jnp.ndarray
    perim_a: jnp.ndarray          # (n+1,) both annulus walls, m
    perim_o: jnp.ndarray          # (n+1,) the pipe's own circumference, m
    share_a: jnp.ndarray          # (n+1,) the pipe's share of the Poiseuille wall force
    alpha_a: jnp.ndarray          # (n+1,) Couette mean velocity fraction of v_p
    perim_i: jnp.ndarray          # bore wall, m
    x_shoulder0: jnp.ndarray      # depth of the BHA top at t = 0
    # mud
    rho_a: jnp.ndarray
    rho_i: jnp.ndarray
    rho_bb: jnp.ndarray
    beta_a: jnp.ndarray
    beta_i: jnp.ndarray
    beta_bb: jnp.ndarray
    n_hb: jnp.ndarray
    couette_k: jnp.ndarray        # (n+1,) annular Couette stress on the pipe = couette_k |v_p|^n
    tab_a: HBTable                # per face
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
    bore_top: str = static_field("open")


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


def make_grid(well: WellParams, n_cells: int, dtype=jnp.float32,
              n_bha_cells: int = _N_BHA_DEFAULT) -> DownholeGrid:
    """Build the two-zone grid (static cell counts; every length, area and mud property may
    be traced, so L_d and L_BHA can be swept and differentiated), with the cased annulus
    above ``well.shoe_depth`` when ``well.casing`` (module docstring, "Casing above a shoe")."""
    n, n_p, n_b = grid_sizes(n_cells, n_bha_cells)
    f = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    L_d, L_bha = f(well.L_d), f(well.L_bha)
    dx_p, dx_b = zone_lengths(L_d, L_bha, n_p, n_b)
    dx_s = (L_d - L_bha) / n_p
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
    r_op, r_ob = jnp.sqrt(A_o / jnp.pi), jnp.sqrt(A_bit / jnp.pi)
    face_idx = jnp.arange(n + 1)
    cell_idx = jnp.arange(n)
    pipe_face = face_idx <= n_p                     # faces above the shoulder cell's centre
    face_len = jnp.where(pipe_face, dx_p, dx_b)
    face_len = jnp.where(face_idx == 0, 0.5 * dx_p, jnp.where(face_idx == n, 0.5 * dx_b, face_len))
    cell_len = jnp.where(cell_idx < n_p, dx_p, jnp.where(cell_idx == n_p, 0.5 * (dx_p + dx_b), dx_b))
    x_sh = L_d - L_bha
    x_cell = jnp.where(cell_idx < n_p, (cell_idx + 0.5) * dx_p, x_sh + (cell_idx - n_p) * dx_b)
    A_ap, A_ab = A_w - A_o, A_w - A_bit
    V_a_cell = jnp.where(cell_idx < n_p, A_ap * dx_p,
                         jnp.where(cell_idx == n_p, 0.5 * (A_ap * dx_p + A_ab * dx_b), A_ab * dx_b))
    idx = jnp.arange(n_p + 1)
    node_mass = jnp.where(idx == 0, 0.5 * lam * dx_s, lam * dx_s)
    node_mass = jnp.where(idx == n_p, m_bha + 0.5 * lam * dx_s, node_mass)
    rho_a = f(well.rho_a)
    node_weight = node_mass * g * cos_t
    # buoyed weight per node (pipe steel only, BHA as steel), for the normal force
    buoy = jnp.where(idx == 0, 0.5 * dx_s, dx_s) * rho_a * A_s
    buoy = jnp.where(idx == n_p, rho_a * (m_bha / f(well.rho_p) + 0.5 * A_s * dx_s), buoy)
    node_normal = jnp.maximum(node_mass - buoy, 0.0) * g * sin_t
    # each node carries one annulus and one bore face (the BHA: n - n_p + 1 of each); the
    # implicit shear coupling of a face sees its share of the node mass; the top node is
    # driven by the hoist (infinite mass)
    n_faces_bha = n - n_p + 1
    face_mass = jnp.where(face_idx < n_p, lam * dx_s / 2.0,
                          (m_bha + 0.5 * lam * dx_s) / (2.0 * n_faces_bha))
    face_mass = jnp.where(face_idx == 0, 1e30, face_mass)
    tau_0, K, n_hb = f(well.tau_0), f(well.K_hb), f(well.n_hb)
    rho_i = f(well.rho_d)
    law = dict(dtype=dtype, friction=well.friction)
    cf_p = concentric_factors(r_op, r_w, n_hb)
    cf_b = concentric_factors(r_ob, r_w, n_hb)
    tab_a = select_faces(pipe_face,
                         hb_table("annulus", r_w - r_op, tau_0, K, n_hb, psi=cf_p["psi"], rho=rho_a, **law),
                         hb_table("annulus", r_w - r_ob, tau_0, K, n_hb, psi=cf_b["psi"], rho=rho_a, **law))
    tab_i = hb_table("pipe", r_i, tau_0, K, n_hb, rho=rho_i, **law)
    zone = lambda key: jnp.where(pipe_face, cf_p[key], cf_b[key])  # noqa: E731
    r_o_face = jnp.where(pipe_face, r_op, r_ob)
    r_out_face = r_w                                 # the annulus' outer wall per face
    A_a = jnp.where(pipe_face, A_ap, A_ab)
    if well.casing:   # static switch: without a casing none of this is traced (module docstring)
        A_ac, r_c = f(well.A_c) - A_o, jnp.sqrt(f(well.A_c) / jnp.pi)
        x_shoe = jnp.minimum(f(well.shoe_depth), x_sh)       # the config refuses a deeper shoe
        # a face is cased when the middle of its momentum length lies above the shoe
        cased = pipe_face & (jnp.where(face_idx == 0, 0.25 * dx_p, face_idx * dx_p) < x_shoe)
        cf_c = concentric_factors(r_op, r_c, n_hb)
        tab_a = select_faces(cased, hb_table("annulus", r_c - r_op, tau_0, K, n_hb, psi=cf_c["psi"], rho=rho_a,
                                             **law), tab_a)
        zone = lambda key, open_zone=zone: jnp.where(cased, cf_c[key], open_zone(key))  # noqa: E731
        r_out_face = jnp.where(cased, r_c, r_w)
        A_a = jnp.where(cased, A_ac, A_a)
        # exact cell volumes: the part of each cell above the shoe holds the cased annulus
        cell_top = jnp.where(cell_idx <= n_p, cell_idx * dx_p, x_sh + (cell_idx - n_p - 0.5) * dx_b)
        V_a_cell = V_a_cell + (A_ac - A_ap) * jnp.clip(x_shoe - cell_top, 0.0, cell_len)
    orifice_k = 0.5 * rho_i * (A_i / (f(well.C_d) * f(well.A_tfa))) ** 2
    p_atm = f(well.p_atm)
    p_top = p_atm + f(well.p_choke)
    x_bit0 = L_d
    return DownholeGrid(
        node_mass=node_mass, node_weight=node_weight, node_normal=node_normal,
        stiffness=f(well.E) * A_s / dx_s, face_len=face_len, face_mass=face_mass,
        cell_len=cell_len, x_cell=x_cell, V_a_cell=V_a_cell,
        p_stat_a=p_top + rho_a * g * cos_t * x_cell,
        A_a=A_a, A_i=A_i, A_o=A_o, A_bit=A_bit, A_w=A_w,
        perim_a=2.0 * jnp.pi * (r_out_face + r_o_face), perim_o=2.0 * jnp.pi * r_o_face,
        share_a=zone("share"), alpha_a=zone("alpha"),
        perim_i=2.0 * jnp.pi * r_i, x_shoulder0=x_sh,
        rho_a=rho_a, rho_i=rho_i, rho_bb=f(well.rho_bb),
        beta_a=f(well.beta_a), beta_i=f(well.beta_d), beta_bb=f(well.beta_bb),
        n_hb=n_hb, couette_k=K * zone("couette_k"), tab_a=tab_a, tab_i=tab_i, orifice_k=orifice_k,
        g_axial=g * cos_t, x_bit0=x_bit0, V_bb0=A_w * f(well.L_bb), p_top=p_top, p_atm=p_atm,
        p_bb_static_bit0=p_top + rho_a * g * cos_t * x_bit0, L_bb0=f(well.L_bb),
        mu_w=f(well.mu_w), p_vap=f(well.p_vap), bore_top=str(well.bore_top))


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
    """Reference profile of the bore at well depth x: full pipe, p_atm at the t = 0 top."""
    return grid.p_atm + grid.rho_i * grid.g_axial * x


def _cavitates(grid) -> bool:
    return grid.bore_top != "closed_linear"


def _floored(grid, p_dev, p_static_abs):
    """The pressure a (possibly cavitated) cell exerts: never below the vapour pressure."""
    if not _cavitates(grid):
        return p_dev
    return jnp.maximum(p_dev, grid.p_vap - p_static_abs)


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
    return p_a, p_i, p_bb, p_abs_min


def _bb_static_at_bit(grid, bit_rise):
    return _p_static_bb(grid, grid.x_bit0 - bit_rise)


def _bha_pressure_force(grid, p_bb, p_i_bottom, p_a_shoulder, bit_rise):
    """Upward pressure force on the BHA (N), all pressures gauge (the string top is in air):
    below-bit pressure on the full bit face, minus the bore pressure on the bore area, minus
    the annulus pressure on the shoulder at the BHA top. Deviations are the exerted ones."""
    x_bit = grid.x_bit0 - bit_rise
    x_sh = grid.x_shoulder0 - bit_rise
    p_face = _p_static_bb(grid, x_bit) + p_bb
    p_bore = _p_static_bore(grid, x_bit) + p_i_bottom
    p_sh = _p_static_annulus(grid, x_sh) + p_a_shoulder
    return ((p_face - grid.p_atm) * grid.A_bit - (p_bore - grid.p_atm) * grid.A_i
            - (p_sh - grid.p_atm) * (grid.A_bit - grid.A_o))


def _surface_deviation(grid, cavity, top_rise):
    """Deviation of the bore's free-surface pressure: the surface pressure (p_atm open, p_vap
    closed) at the level cavity/A_d below the risen pipe top, against the reference profile."""
    p_surf = grid.p_atm if grid.bore_top == "open" else grid.p_vap
    return p_surf - _p_static_bore(grid, cavity / grid.A_i - top_rise)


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
    return state.cavity / grid.A_i


def _cap_force(grid, state):
    """Upward force of the bore pressure on a closed pipe top (N); zero if the top is open."""
    if grid.bore_top == "open":
        return jnp.zeros_like(state.p_bb)
    return (bore_top_pressure(state, grid) - grid.p_atm) * grid.A_i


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
    head = grid.rho_i * grid.g_axial / grid.A_i
    if grid.bore_top == "closed_linear":
        cavity0 = z
    else:
        p_surf_dev = 0.0 if grid.bore_top == "open" else grid.p_vap - grid.p_atm
        cavity0 = jnp.maximum(p_surf_dev - dev0, 0.0) / head
    f_bit = _bha_pressure_force(grid, z, dev0, z, z)
    # node balance T_{j-1} = T_j + W_j, with the BHA: T_{n_p-1} = W_bha - f_bit
    below = _set_last(grid.node_weight[1:], grid.node_weight[-1] - f_bit)
    tension = jnp.cumsum(below[::-1])[::-1]
    return DownholeState(tension=tension, v=jnp.zeros(n_p + 1, dtype), top_rise=z, bit_rise=z,
                         p_a=jnp.zeros(n, dtype), q_a=jnp.zeros(n + 1, dtype),
                         p_i=jnp.full(n, dev0, dtype), q_i=jnp.zeros(n + 1, dtype), p_bb=z,
                         cavity=jnp.asarray(cavity0, dtype))


def hook_load(state: DownholeState, grid: DownholeGrid):
    """Force the string exerts on the hook (N, down-positive): top-cell tension plus the
    weight of the top half cell minus the bore pressure on a closed top."""
    return state.tension[0] + grid.node_weight[0] - _cap_force(grid, state)


def bottom_hole_pressure(state: DownholeState, grid: DownholeGrid):
    """Absolute pressure at the well bottom (Pa)."""
    x_bottom = grid.x_bit0 + grid.L_bb0
    p_bb = _floored(grid, state.p_bb, _bb_static_at_bit(grid, state.bit_rise))
    return _p_static_bb(grid, x_bottom) + p_bb


def downhole_step(state: DownholeState, v_top, grid: DownholeGrid, dt: float):
    """Advance the string and the mud by ``dt`` with the string top moving at ``v_top``.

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
    p_a, p_i, p_bb, p_abs_min = _exerted(grid, state)
    # 1) string predictor: tension, gravity and the BHA pressure force (no mud shear yet)
    f_bha = _bha_pressure_force(grid, p_bb, p_i[-1], p_a[n_p], state.bit_rise)
    force = (jnp.concatenate([zero1, state.tension]) - jnp.concatenate([state.tension, zero1])
             - grid.node_weight)
    force = _set_last(force, force[-1] + f_bha)
    v_star = _set_first(v_old + dt * force / m, v_top)
    vp_star = _faces_from_nodes(v_star, n_faces)
    vp_old = _faces_from_nodes(v_old, n_faces)

    # 2) annulus flows: Poiseuille part x = u - alpha v_p with implicit HB friction
    p_above = jnp.concatenate([zero1, p_a])                  # top boundary: p' = 0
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
        w0 = jnp.minimum(w0, state.cavity / (dt * grid.A_i))
    elif grid.bore_top == "closed_linear":
        w0 = jnp.zeros_like(w0)
    w_new = _set_first(w_new, w0)
    q_i = w_new * grid.A_i
    cavity = jnp.maximum(state.cavity - dt * q_i[0], 0.0)   # an open, full top spills

    # 5) tensions and pressures from the new velocities and flows
    tension = state.tension + dt * grid.stiffness * (v_new[:-1] - v_new[1:])
    # the BHA shoulder moving up displaces (A_bit - A_o) v of the shoulder cell
    sweep = jnp.zeros_like(state.p_a).at[n_p].set((grid.A_bit - grid.A_o) * v_new[-1])
    p_a_new = state.p_a + dt * grid.beta_a / grid.V_a_cell * (q_a[1:] - q_a[:-1] + sweep)
    p_i_new = state.p_i + dt * (grid.beta_i / (grid.A_i * grid.cell_len) * (q_i[1:] - q_i[:-1])
                                + grid.rho_i * grid.g_axial * 0.5 * (vp_new[1:] + vp_new[:-1]))
    v_bit = v_new[-1]
    bit_rise = state.bit_rise + dt * v_bit
    V_bb = grid.V_bb0 + grid.A_bit * 0.5 * (state.bit_rise + bit_rise)
    p_bb_new = state.p_bb + dt * grid.beta_bb / V_bb * (-q_a[-1] - q_i[-1] - grid.A_bit * v_bit)
    top_rise = state.top_rise + dt * v_top
    new = DownholeState(tension=tension, v=v_new, top_rise=top_rise,
                        bit_rise=bit_rise, p_a=p_a_new, q_a=q_a, p_i=p_i_new, q_i=q_i, p_bb=p_bb_new,
                        cavity=cavity)
    # mud shear on the string below its top node (up-positive, N): the drag the hook feels
    drag_annulus = (jnp.sum(imp_a[1:]) - jnp.sum((drag_c * vp_new)[1:])) / dt
    info = {"q_out_top": q_a[0], "q_bit": -q_i[-1], "p_abs_min": p_abs_min,
            "drag_annulus": drag_annulus, "drag_bore": jnp.sum(imp_i[1:]) / dt}
    return new, info
