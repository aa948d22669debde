"""The string/well grid (thesis ch. 3): sizes, wave speeds and the CFL check, and
:func:`make_grid`, every static and traced coefficient the step of
:mod:`jaxtrip.model.downhole` reads.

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

A well schematic (static ``well.schematic``)
--------------------------------------------
Riser, casings and liners, open-hole sections and string sections (BHA, heavy-weight and
drill pipe) on the same faces: :mod:`jaxtrip.model.well_schematic` replaces the areas,
volumes, masses, stiffness and friction tables above per face and adds the string's shoulders.

The open hole below the bit (static ``sim.n_bb_cells``, traced ``well.L_bb``)
-------------------------------------------------------------------------
The hole from the bit to the well bottom is ``m = sim.n_bb_cells`` mud cells of equal length
``dx_bb = L_bb / m`` in the open hole (area A_w, wall 2 pi r_w, pipe-flow Herschel-Bulkley
friction on the hole radius, density rho_bb, bulk modulus beta_bb). Cell 0 is the *bit cell*:
it takes the float-valve and annulus flows and the bit's displacement (its volume
``A_w dx_bb + A_bit * bit_rise`` grows as the bit rises), so ``m = 1`` (the default) is the
thesis's one lumped below-bit volume, bit for bit. Cells 1..m-1 are the column below it
(issue #17: when the bit is far off bottom the hole below it is a long mud column with its own
inertia, friction and wave travel), joined by ``m - 1`` momentum faces; the well bottom is a
wall. The counts are static and the length traced, so bit depths with the same counts batch.
"""
from __future__ import annotations

import math

import jax.numpy as jnp

from .params import SimParams, WellParams
from .pytree import pytree_dataclass, static_field
from .rheology import HBTable, concentric_factors, hb_table, select_faces
from .well_schematic import SectionData, parse_schematic, schematic_grid

__all__ = ["DownholeGrid", "make_grid", "check_cfl", "grid_sizes", "zone_lengths", "wave_speeds"]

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
              n_bha_cells: int = _N_BHA_DEFAULT, n_bb_cells: int = 1) -> None:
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
    m = int(n_bb_cells)
    if m < 1:
        raise ValueError(f"sim.n_bb_cells = {n_bb_cells}: the hole below the bit needs at least 1 cell")
    dx_bb = float(well.L_bb) / m
    if m > 1:
        courant = speeds["below_bit"] * dt / dx_bb
        if courant > courant_max:
            raise ValueError(
                f"sim.dt = {dt:g} s is unstable with sim.n_bb_cells = {m}: the below-bit mud wave (c = "
                f"{speeds['below_bit']:.0f} m/s, cell {dx_bb:.1f} m of well.L_bb = {float(well.L_bb):g} m) has "
                f"Courant number {courant:.2f} > {courant_max}; use fewer below-bit cells or a smaller sim.dt")
    # below-bit (bit) cell between the two half faces and the column face (LC oscillator)
    A_bit = float(well.A_d) + float(well.m_bha) / (float(well.rho_p) * float(well.L_bha))
    A_ab = float(well.A_w) - A_bit
    V_bb = float(well.A_w) * dx_bb
    k_bb = well.beta_bb / V_bb * (A_ab / (well.rho_a * 0.5 * dx_b) + well.A_d / (well.rho_d * 0.5 * dx_b)
                                  + (float(well.A_w) / (well.rho_bb * dx_bb) if m > 1 else 0.0))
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
    # the column below the bit cell (sim.n_bb_cells - 1 cells; empty when 1)
    col_dx: jnp.ndarray           # m, cell length and face spacing dx_bb
    col_x: jnp.ndarray            # (m-1,) m, cell-centre depths at t = 0
    col_V: jnp.ndarray            # (m-1,) m^3
    perim_w: jnp.ndarray          # m, the hole wall
    tab_bb: HBTable | None        # pipe-flow law on the hole radius (None without a column)
    sections: SectionData | None = None   # the schematic's shoulders and bore volumes (None without)
    bore_top: str = static_field("open")


def make_grid(well: WellParams, n_cells: int, dtype=jnp.float32,
              n_bha_cells: int = _N_BHA_DEFAULT, n_bb_cells: int = 1) -> DownholeGrid:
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
    m_bb = int(n_bb_cells)
    if m_bb < 1:
        raise ValueError(f"sim.n_bb_cells = {n_bb_cells}: the hole below the bit needs at least 1 cell")
    L_bb = f(well.L_bb)
    col_dx = L_bb / m_bb
    col_idx = jnp.arange(1, m_bb, dtype=dtype)
    tab_bb = (hb_table("pipe", r_w, tau_0, K, n_hb, rho=f(well.rho_bb), **law) if m_bb > 1 else None)
    fields = dict(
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
        g_axial=g * cos_t, x_bit0=x_bit0, V_bb0=A_w * col_dx, p_top=p_top, p_atm=p_atm,
        p_bb_static_bit0=p_top + rho_a * g * cos_t * x_bit0, L_bb0=L_bb,
        mu_w=f(well.mu_w), p_vap=f(well.p_vap),
        col_dx=col_dx, col_x=x_bit0 + (col_idx + 0.5) * col_dx, col_V=A_w * col_dx * jnp.ones_like(col_idx),
        perim_w=2.0 * jnp.pi * r_w, tab_bb=tab_bb)
    sch = parse_schematic(well.schematic)
    if sch is not None:   # static: a well schematic (jaxtrip.model.well_schematic); never with well.casing
        if well.casing:
            raise ValueError("well.casing = true together with well.schematic: the schematic holds the casings")
        base = dict(x_sh=x_sh, dx_p=dx_p, dx_b=dx_b, col_dx=col_dx, m_bb=m_bb)
        sec = schematic_grid(sch, well, base, n=n, n_p=n_p, dtype=dtype, law=law)
        node_steel = sec.pop("node_steel")
        sec["node_weight"] = sec["node_mass"] * g * cos_t
        sec["node_normal"] = jnp.maximum(sec["node_mass"] - rho_a * node_steel, 0.0) * g * sin_t
        sec["orifice_k"] = 0.5 * rho_i * (sec["sections"].A_i_bit / (f(well.C_d) * f(well.A_tfa))) ** 2
        fields.update(sec)
    return DownholeGrid(**fields, bore_top=str(well.bore_top))


# ---------------------------------------------------------------- node <-> face maps
