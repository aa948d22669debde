"""A floater's well schematic on the string/well grid (issue #29): the annulus' outer wall
(riser, casings, liners, open hole) and the string (BHA components, heavy-weight pipe, drill
pipe) as functions of depth.

The schematic is ``well.schematic``, a static JSON text in SI (written by
:mod:`jaxtrip.config.schematic` from the drilling-terms tables, or by :func:`schematic_json`)::

    {"wall": [[x_bottom, A_wall], ...],            # from the annulus top (rig floor) down
     "string": [[length, A_outer, A_bore, lambda], ...],   # from the bit up, below the top pipe
     "n_bha": k,                                   # the first k sections are the rigid BHA
     "shoe": x_shoe,                               # the last casing or liner shoe (0: none)
     "joints": [[i, f, od, od_tj, id, id_tj], ...]}  # optional: tool joints (below)

The top pipe (the drill pipe at the rig floor) is the model's ``A_d``, ``lambda_d`` and takes
the rest of ``L_d``; string index ``i = len(string)`` in ``joints`` is the top pipe. A section
with tool joints has the volume-equivalent areas in ``string`` (``A_d``, ``lambda_d`` for the
top pipe) and its body's and tool joints' diameters in ``joints`` (``f`` the tool-joint
fraction of its length), from which :mod:`jaxtrip.model.tool_joints` gives its faces' friction laws;
without ``joints`` the key is absent and the text, the program and its bits are as before.
The BHA's length is ``L_bha`` (= the sum of its k components) and its mass ``m_bha``.
The last wall section extends below its listed bottom (the hole to TD).

On the grid (:func:`schematic_grid`; the two-zone grid of :mod:`jaxtrip.model.well_grid`
with its face positions, so the cell counts stay static and every length traced):

* annulus faces: outer wall from the section holding the middle of the face's momentum length,
  the string's outer radius from the section at the face (at most half a cell from the true
  boundary: the error of not placing faces on section boundaries, measured by
  ``tests/test_schematic.py`` against the exact section-by-section solution within 3 %);
  area, perimeters, concentric factors and the friction table per face from the
  (wall, string) pair found there (a section with tool joints: their series law);
* cell volumes (annulus, bore, below the bit) are exact integrals of the piecewise-constant
  areas; node masses and the pipe's stiffness (series springs, E / int dy / A_steel) exact too
  (with tool joints: the length-weighted steel area for the mass, body and tool joint in series,
  (1 - f) / A_body + f / A_tj, for the compliance);
  the faces of the column below the bit (``sim.n_bb_cells`` > 1) take the wall they lie in
  (area, wall, friction), so a bit high in the casing sees the liner and the hole below it;
* every section boundary of the string is a *shoulder*: the annulus pressure acts on its
  outer step and the bore pressure on its inner step (true-wall-tension forces, the bit face
  as before), and an outer step moving up displaces dA_o v from the annulus cell holding it,
  so statics (buoyed hook load) and the volume balance are exact. Shoulders inside the BHA
  act on the rigid BHA; along the elastic pipe they are shared by the two nearest nodes
  (linear hat weights, the hoist's node 0 share moved to node 1; the displacement uses the
  same weights, so the coupling is lossless). A shoulder above the bore's mud level sees the
  surface pressure inside, not the column's continuation.

Without a schematic (``well.schematic = ""``, the default) nothing here is used: the thesis's
grid bit for bit.
"""
from __future__ import annotations

import json

import jax.numpy as jnp

from .pytree import pytree_dataclass
from .rheology import concentric_factors, hb_table, select_faces
from .tool_joints import annulus_table, bore_table

__all__ = ["Schematic", "SectionData", "parse_schematic", "schematic_json", "schematic_grid", "step_integral"]


class Schematic:
    """A parsed ``well.schematic``: ``wall`` ((x_bottom, A_wall), ...) from the top, ``string``
    ((length, A_outer, A_bore, lambda), ...) from the bit up, ``n_bha``."""

    def __init__(self, wall, string, n_bha, shoe=0.0, joints=()):
        self.wall = tuple((float(x), float(a)) for x, a in wall)
        self.string = tuple(tuple(float(v) for v in s) for s in string)
        self.n_bha = int(n_bha)
        self.shoe = float(shoe)
        #: {string index (len(string) = the top pipe): (f, od, od_tj, id, id_tj)}, m
        self.joints = {int(j[0]): tuple(float(v) for v in j[1:]) for j in joints}

    @property
    def lower_length(self) -> float:
        """Length of the sections below the top pipe (BHA, heavy-weight pipe), m."""
        return sum(s[0] for s in self.string)

    @property
    def bha_length(self) -> float:
        return sum(s[0] for s in self.string[:self.n_bha])

    @property
    def bha_mass(self) -> float:
        return sum(s[0] * s[3] for s in self.string[:self.n_bha])

    @property
    def total_depth(self) -> float:
        return self.wall[-1][0]


def schematic_json(wall, string, n_bha: int, shoe: float = 0.0, joints=()) -> str:
    """The canonical ``well.schematic`` text (SI; see the module docstring; ``shoe``: the last
    casing or liner shoe, where the open hole starts, 0 for none; ``joints``: the tool joints,
    ``(i, f, od, od_tj, id, id_tj)`` each)."""
    d = {"wall": [[float(x), float(a)] for x, a in wall],
         "string": [[float(v) for v in s] for s in string], "n_bha": int(n_bha), "shoe": float(shoe)}
    if joints:
        d["joints"] = [[int(j[0])] + [float(v) for v in j[1:]] for j in joints]
    return json.dumps(d, separators=(",", ":"))


def parse_schematic(text: str) -> Schematic | None:
    """``well.schematic`` parsed (None for the default empty text); ValueError naming the key
    for a malformed text."""
    if not text:
        return None
    try:
        d = json.loads(text)
        sch = Schematic(d["wall"], d["string"], d["n_bha"], d.get("shoe", 0.0), d.get("joints", ()))
    except (ValueError, KeyError, TypeError) as e:
        raise ValueError(f"well.schematic = {text[:60]!r}...: not a schematic ({e})") from None
    if not sch.wall or not 1 <= sch.n_bha <= len(sch.string):
        raise ValueError(f"well.schematic: needs at least one wall section and 1 <= n_bha <= "
                         f"{len(sch.string)} string sections (got n_bha = {sch.n_bha})")
    return sch


def step_integral(base, steps, a, b):
    """int_a^b f(x) dx of the step function f = base + sum_i d_i H(x - s_i), ``steps`` a list of
    (s_i, d_i): exact for any a <= b (arrays broadcast)."""
    out = base * (b - a)
    for s, d in steps:
        out = out + d * jnp.clip(b - jnp.maximum(a, s), 0.0, None)
    return out


def _steps(values, bounds):
    """((s_i, v_i - v_{i-1}), ...) of a piecewise-constant function with values[0] above bounds[0]."""
    return [(s, values[i + 1] - values[i]) for i, s in enumerate(bounds)]


def _sample(values, bounds, x):
    """The piecewise-constant function at x (a boundary belongs to the section above it)."""
    out = jnp.full_like(x, values[0])
    for i, s in enumerate(bounds):
        out = jnp.where(x > s, values[i + 1], out)
    return out


def _index(bounds, x):
    """Index of the section holding x (as :func:`_sample`)."""
    out = jnp.zeros(jnp.shape(x), jnp.int32)
    for s in bounds:
        out = out + (x > s).astype(jnp.int32)
    return out


@pytree_dataclass
class SectionData:
    """The schematic's per-grid data the step reads (:func:`schematic_grid`)."""

    V_i_cell: jnp.ndarray         # (n,) bore volume per cell, m^3
    A_i_top: jnp.ndarray          # bore area at the pipe top (the free surface), m^2
    A_i_bit: jnp.ndarray          # bore area at the bit (the float valve), m^2
    sh_depth: jnp.ndarray         # (J,) along-string depth of each shoulder at t = 0, m
    sh_cell: jnp.ndarray          # (J, n) one-hot rows: the annulus / bore cell holding it (dense: no
    #                               gather or scatter in the batched step)
    sh_dA_o: jnp.ndarray          # (J,) outer area below minus above, m^2
    sh_dA_i: jnp.ndarray          # (J,) bore area above minus below, m^2
    sh_node_w: jnp.ndarray        # (J, n_p+1) weights of the string nodes (force and displacement)


def _string_layout(sch: Schematic, f, L_d, A_d, lam_top, rho_p):
    """Section boundaries along the string (from its top, t = 0), top to bit, and the per-section
    (A_outer, A_bore, lambda, A_steel) top to bit."""
    secs = list(reversed(sch.string))              # top-most lower section first
    lengths_below = [sum(s[0] for s in sch.string[:i]) for i in range(len(sch.string) + 1)]
    bounds = [L_d - f(lengths_below[len(sch.string) - j]) for j in range(len(sch.string))]
    A_o = [A_d + lam_top / rho_p] + [f(s[1]) for s in secs]
    A_i = [A_d] + [f(s[2]) for s in secs]
    lam = [lam_top] + [f(s[3]) for s in secs]
    return bounds, A_o, A_i, lam


def schematic_grid(sch: Schematic, well, base: dict, *, n: int, n_p: int, dtype, law: dict) -> dict:
    """The fields of :class:`~jaxtrip.model.well_grid.DownholeGrid` that the schematic changes,
    given the two-zone grid's ``base`` fields (face positions, lengths, mud), as a dict."""
    f = lambda x: jnp.asarray(x, dtype)  # noqa: E731
    L_d, L_bha, rho_p = f(well.L_d), f(well.L_bha), f(well.rho_p)
    x_sh, dx_p, dx_b = base["x_sh"], base["dx_p"], base["dx_b"]
    dx_s = x_sh / n_p
    tau_0, K, n_hb = f(well.tau_0), f(well.K_hb), f(well.n_hb)
    rho_a, rho_i = f(well.rho_a), f(well.rho_d)
    bounds, A_o, A_i, lam = _string_layout(sch, f, L_d, f(well.A_d), f(well.lambda_d), rho_p)
    A_s = [a - b for a, b in zip(A_o, A_i)]
    w_bounds = [f(x) for x, _ in sch.wall[:-1]]
    A_wall = [f(a) for _, a in sch.wall]
    # face positions (t = 0): pipe faces k dx_p, the BHA's below the shoulder cell
    k = jnp.arange(n + 1, dtype=dtype)
    x_face = jnp.where(k <= n_p, k * dx_p, x_sh + (k - n_p - 0.5) * dx_b)
    x_face = jnp.where(k == n, L_d, x_face)
    x_mid = jnp.where(k == 0, 0.25 * dx_p, jnp.where(k == n, L_d - 0.25 * dx_b, x_face))
    top, bot = x_face[:-1], x_face[1:]
    # annulus per face: wall at the momentum middle, string at the face
    iw, js = _index(w_bounds, x_mid), _index(bounds, x_face)
    A_o_face = _sample(A_o, bounds, x_face)
    A_wall_face = _sample(A_wall, w_bounds, x_mid)
    r_out, r_o = jnp.sqrt(A_wall_face / jnp.pi), jnp.sqrt(A_o_face / jnp.pi)
    # one annulus law per (wall, outer diameter) pair: string sections of one OD share it (the
    # top pipe's OD is traced, so it is its own); the concentric factors' bisection stops at
    # 2^-20 of the bracket, its Newton step then converges to float64 (the thesis grid keeps 48)
    ods = sorted({s[1] for s in sch.string})
    od_of = [len(ods)] + [ods.index(s[1]) for s in reversed(sch.string)]     # per section, top to bit
    A_od = [f(a) for a in ods] + [A_o[0]]
    ju = jnp.asarray(od_of, jnp.int32)[js]
    tab_a, zone = None, {}
    for w in range(len(A_wall)):
        rw = jnp.sqrt(A_wall[w] / jnp.pi)
        for j in range(len(A_od)):
            ro = jnp.sqrt(A_od[j] / jnp.pi)
            cf = concentric_factors(ro, rw, n_hb, n_bisect=20)
            tab = hb_table("annulus", rw - ro, tau_0, K, n_hb, psi=cf["psi"], rho=rho_a, **law)
            mask = (iw == w) & (ju == j)
            tab_a = tab if tab_a is None else select_faces(mask, tab, tab_a)
            for key in ("share", "alpha", "couette_k"):
                zone[key] = cf[key] if key not in zone else jnp.where(mask, cf[key], zone[key])
    # bore per face
    A_i_face = _sample(A_i, bounds, x_face)
    tab_i = None
    for j in range(len(A_i)):
        tab = hb_table("pipe", jnp.sqrt(A_i[j] / jnp.pi), tau_0, K, n_hb, rho=rho_i, **law)
        tab_i = tab if tab_i is None else select_faces(js == j, tab, tab_i)
    if sch.joints:   # static: the tool joints' series laws over their sections' faces
        tab_a, tab_i = _joint_tables(sch, tab_a, tab_i, A_wall, iw, js,
                                     dict(tau_0=tau_0, K=K, n=n_hb, rho_a=rho_a, rho_i=rho_i), law)
    # exact volumes
    V_wall = step_integral(A_wall[0], _steps(A_wall, w_bounds), top, bot)
    V_a_cell = V_wall - step_integral(A_o[0], _steps(A_o, bounds), top, bot)
    V_i_cell = step_integral(A_i[0], _steps(A_i, bounds), top, bot)
    # the string: nodes at y_j = j dx_s down to the BHA top; elastic pipe above it
    y = jnp.arange(n_p + 1, dtype=dtype) * dx_s
    lo, hi = jnp.clip(y - 0.5 * dx_s, 0.0, x_sh), jnp.clip(y + 0.5 * dx_s, 0.0, x_sh)
    node_mass = step_integral(lam[0], _steps(lam, bounds), lo, hi)
    node_steel = step_integral(A_s[0], _steps(A_s, bounds), lo, hi)
    m_bha = f(well.m_bha)
    last = jnp.arange(n_p + 1) == n_p
    node_mass = node_mass + jnp.where(last, m_bha, 0.0)
    node_steel = node_steel + jnp.where(last, m_bha / rho_p, 0.0)
    inv_A = [1.0 / a for a in A_s]
    steel = lambda o, d: jnp.pi / 4.0 * (f(o) ** 2 - f(d) ** 2)  # noqa: E731
    for i, (frac, od, od_tj, d_in, id_tj) in sch.joints.items():   # body and tool joint in series
        inv_A[len(sch.string) - i] = (1.0 - frac) / steel(od, d_in) + frac / steel(od_tj, id_tj)
    compliance = step_integral(inv_A[0], _steps(inv_A, bounds), y[:-1], y[1:])   # int dy / A_steel
    # shoulders: every boundary of the string (top to bit)
    sh_depth = jnp.stack(bounds)
    sh_dA_o = jnp.stack([A_o[j + 1] - A_o[j] for j in range(len(bounds))])
    sh_dA_i = jnp.stack([A_i[j] - A_i[j + 1] for j in range(len(bounds))])
    cell = jnp.sum((x_face[None, 1:-1] <= sh_depth[:, None]).astype(jnp.int32), axis=1)
    sh_cell = (jnp.arange(n)[None, :] == cell[:, None]).astype(dtype)
    hat = jnp.maximum(1.0 - jnp.abs(y[None, :] - sh_depth[:, None]) / dx_s, 0.0)
    in_bha = sh_depth[:, None] >= x_sh - 1e-6 * dx_s
    sh_node_w = jnp.where(in_bha, last[None, :].astype(dtype), hat)
    # node 0 follows the hoist (its force never reaches the hook load): a shoulder within the top
    # string cell acts on node 1 instead, with the same weights for its displacement
    sh_node_w = sh_node_w.at[:, 1].add(sh_node_w[:, 0]).at[:, 0].set(0.0)
    # below the bit: the wall there; exact volumes of the bit cell and the column
    A_w_bit = _sample(A_wall, w_bounds, L_d + 1e-6 * dx_b)
    col_dx = base["col_dx"]
    m_bb = base["m_bb"]
    edges = L_d + jnp.arange(m_bb + 1, dtype=dtype) * col_dx
    V_bb_cells = step_integral(A_wall[0], _steps(A_wall, w_bounds), edges[:-1], edges[1:])
    # the column's faces (between its cells) take the wall they lie in: area, wall and friction
    x_col = edges[1:-1]
    A_col = _sample(A_wall, w_bounds, x_col)
    tab_bb = None
    if m_bb > 1:
        iw_col = _index(w_bounds, x_col)
        for w in range(len(A_wall)):
            tab = hb_table("pipe", jnp.sqrt(A_wall[w] / jnp.pi), tau_0, K, n_hb, rho=f(well.rho_bb), **law)
            tab_bb = tab if tab_bb is None else select_faces(iw_col == w, tab, tab_bb)
    face_mass = jnp.where(jnp.arange(n + 1) < n_p, 0.5 * node_mass[jnp.minimum(jnp.arange(n + 1), n_p)],
                          node_mass[n_p] / (2.0 * (n - n_p + 1)))
    face_mass = jnp.where(jnp.arange(n + 1) == 0, 1e30, face_mass)
    return dict(
        node_mass=node_mass, node_steel=node_steel, stiffness=f(well.E) / compliance, face_mass=face_mass,
        V_a_cell=V_a_cell, A_a=A_wall_face - A_o_face, A_i=A_i_face, A_bit=A_o[-1],
        perim_a=2.0 * jnp.pi * (r_out + r_o), perim_o=2.0 * jnp.pi * r_o,
        share_a=zone["share"], alpha_a=zone["alpha"], couette_k=K * zone["couette_k"],
        perim_i=2.0 * jnp.pi * jnp.sqrt(A_i_face / jnp.pi), tab_a=tab_a, tab_i=tab_i,
        V_bb0=V_bb_cells[0], col_V=V_bb_cells[1:], A_w=A_col if m_bb > 1 else A_w_bit,
        perim_w=2.0 * jnp.pi * jnp.sqrt((A_col if m_bb > 1 else A_w_bit) / jnp.pi), tab_bb=tab_bb,
        sections=SectionData(V_i_cell=V_i_cell, A_i_top=A_i[0], A_i_bit=A_i[-1], sh_depth=sh_depth,
                             sh_cell=sh_cell, sh_dA_o=sh_dA_o, sh_dA_i=sh_dA_i, sh_node_w=sh_node_w))


def _joint_tables(sch: Schematic, tab_a, tab_i, A_wall, iw, js, mud: dict, law: dict):
    """The annulus and bore laws with the series laws of the sections with tool joints on
    their faces (annulus per wall and section, bore per section; :mod:`jaxtrip.model.tool_joints`)."""
    f = lambda x: jnp.asarray(x, law["dtype"])  # noqa: E731
    hb = (mud["tau_0"], mud["K"], mud["n"])
    for i, (frac, od, od_tj, d_in, id_tj) in sorted(sch.joints.items()):
        j = len(sch.string) - i                         # the layout's index, top to bit
        for w, A in enumerate(A_wall):
            tab = annulus_table(jnp.sqrt(A / jnp.pi), f(frac), f(0.5 * od), f(0.5 * od_tj), *hb, rho=mud["rho_a"], **law)
            tab_a = select_faces((iw == w) & (js == j), tab, tab_a)
        tab_i = select_faces(js == j, bore_table(f(frac), f(d_in), f(id_tj), *hb, rho=mud["rho_i"], **law), tab_i)
    return tab_a, tab_i
