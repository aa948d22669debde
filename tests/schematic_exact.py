"""Independent reference for a well schematic: geometry, statics, steady swab/surge, acoustics.

Test-only, pure numpy/scipy.  The only project-local import is ``exact_annulus`` (same tests
folder): nothing from jaxtrip.

Inputs (plain Python)
---------------------
``wall``: list of ``(x_bottom_m, diameter_m)`` from the TOP.  Entry j is the annulus outer wall
    (riser ID, then the innermost casing/liner ID covering each depth, then open-hole diameter)
    over ``x_bottom[j-1] < x <= x_bottom[j]`` (``x_bottom[-1]`` = 0 for j = 0).  Contiguous by
    construction; the last ``x_bottom`` is the well's total depth TD.
``string``: list of dicts from the BIT UP, ``{"length": m, "od": m, "id": m, "mass": kg/m}``.
    The LAST entry (the top drill pipe) has ``length None`` and takes the rest up to depth 0
    (a number is accepted if it closes the string to depth 0 within 1e-9 m).
``bit_depth``: m, the total string length (the string hangs from depth 0 to the bit).

Conventions
-----------
* Depth x is DOWN-positive from the rig floor (x = 0).  Section k of the string (k = 0 at the
  bit) spans ``bit_depth - sum_{j<=k} L_j  <=  x  <=  bit_depth - sum_{j<k} L_j``.
* Radii: ``r_out`` = wall (hole/casing/riser) radius, ``r_o`` = string outer radius od/2,
  ``r_i`` = string bore radius id/2.  Areas: A_wall = pi r_out^2, A_outer = pi r_o^2,
  A_bore = pi r_i^2, A_annulus = A_wall - A_outer, A_steel = A_outer - A_bore.
* Velocities and flows are UP-positive (as in ``exact_annulus``): the pipe velocity v_p > 0 is
  a trip OUT, v_p < 0 a trip IN; ``Q`` is the annulus volume flow, up-positive.
* Pressures: Pa.  ``dpdx`` is the depth-positive frictional gradient returned by
  ``exact_annulus.concentric_moving_wall``; the change of bottom-hole pressure is
  int_0^{bit} dpdx dx, so a swab (trip out) is NEGATIVE and a surge (trip in) POSITIVE.
* Acoustics: the volume velocity ``Q`` of the duct model is DOWN-positive (x direction).
"""
from __future__ import annotations

import math
import os
import sys

import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import exact_annulus as _ea  # noqa: E402

__all__ = [
    "wall_sections",
    "string_sections",
    "intervals",
    "steady_swab",
    "static_bottom_hole_pressure",
    "hook_load_buoyed",
    "annulus_volume",
    "bore_volume",
    "below_bit_volume",
    "annulus_first_mode_period",
    "uniform_quarter_wave_period",
    "annulus_segments",
]

_TOL = 1e-9   # m: boundaries closer than this are merged


# ----------------------------------------------------------------------------- geometry
def wall_sections(wall):
    """Wall pieces as a list of dicts ``{"top", "bottom", "diameter", "r_out"}`` from the top.

    Piece j spans ``[x_bottom[j-1], x_bottom[j]]`` (0 for j = 0); ``r_out = diameter / 2``.
    Raises ValueError unless the bottoms strictly increase from > 0 and diameters are > 0.
    The last bottom is TD.
    """
    out, top = [], 0.0
    for xb, d in wall:
        xb, d = float(xb), float(d)
        if not xb > top + _TOL:
            raise ValueError(f"wall bottoms must increase strictly from 0 (got {xb} after {top})")
        if not d > 0.0:
            raise ValueError("wall diameters must be > 0")
        out.append({"top": top, "bottom": xb, "diameter": d, "r_out": 0.5 * d})
        top = xb
    if not out:
        raise ValueError("empty wall")
    return out


def string_sections(string, bit_depth):
    """String sections as dicts ``{"top", "bottom", "length", "od", "id", "mass", "index"}``,
    ordered from the BIT UP (index k = position in ``string``).

    bottom_k = bit_depth - sum_{j<k} L_j, top_k = bottom_k - L_k; the last entry's
    L = bit_depth - sum_{j<last} L_j (> 0 required).  Requires 0 <= id < od.
    """
    bit_depth = float(bit_depth)
    if not bit_depth > 0.0:
        raise ValueError("bit_depth must be > 0")
    if not string:
        raise ValueError("empty string")
    out, bottom = [], bit_depth
    for k, s in enumerate(string):
        last = k == len(string) - 1
        od, idd, mass = float(s["od"]), float(s["id"]), float(s["mass"])
        if not (0.0 <= idd < od):
            raise ValueError(f"string section {k}: need 0 <= id < od")
        L = s.get("length")
        if last:
            rest = bottom
            if L is not None and abs(float(L) - rest) > _TOL:
                raise ValueError(f"top section length {L} does not reach depth 0 (needs {rest})")
            L = rest
            if not L > _TOL:
                raise ValueError("the lower sections already fill bit_depth: no top section left")
        else:
            if L is None:
                raise ValueError(f"only the last (top) section may have length None (index {k})")
            L = float(L)
            if not L > 0.0:
                raise ValueError(f"string section {k}: length must be > 0")
            if L > bottom - _TOL:
                raise ValueError("string sections longer than bit_depth")
        top = 0.0 if last else bottom - L
        out.append({"top": top, "bottom": bottom, "length": bottom - top, "od": od, "id": idd,
                    "mass": mass, "index": k})
        bottom = top
    return out


def _find(pieces, x):
    for p in pieces:
        if p["top"] <= x <= p["bottom"]:
            return p
    raise ValueError(f"depth {x} not covered")


def intervals(wall, string, bit_depth):
    """Split 0..bit_depth at the union of all wall and string boundaries.

    Returns ``(above, below)``:
      * ``above``: list of dicts from the top, one per interval between consecutive boundaries
        in [0, bit_depth] (boundaries closer than 1e-9 m merged), each with
        ``top, bottom, length, r_out`` (wall radius), ``r_o`` (string outer radius od/2),
        ``r_i`` (bore radius id/2), ``A_wall = pi r_out^2``, ``A_outer = pi r_o^2``,
        ``A_bore = pi r_i^2``, ``A_annulus = A_wall - A_outer``, ``string_index``,
        ``wall_index``.  Raises ValueError where r_o >= r_out (string does not fit).
      * ``below``: the below-bit part bit_depth..TD split at the wall boundaries: dicts with
        ``top, bottom, length, r_out, A_wall, wall_index`` (empty list when bit_depth = TD).
    Raises ValueError if bit_depth > TD.
    """
    ws = wall_sections(wall)
    TD = ws[-1]["bottom"]
    bit_depth = float(bit_depth)
    if bit_depth > TD + _TOL:
        raise ValueError(f"bit_depth {bit_depth} below TD {TD}")
    ss = string_sections(string, bit_depth)
    pts = sorted({0.0, bit_depth} | {w["bottom"] for w in ws if w["bottom"] < bit_depth}
                 | {s["top"] for s in ss})
    merged = [pts[0]]
    for x in pts[1:]:
        if x - merged[-1] > _TOL:
            merged.append(x)
    merged[-1] = bit_depth
    above = []
    for a, b in zip(merged[:-1], merged[1:]):
        m = 0.5 * (a + b)
        w = _find(ws, m)
        s = _find(ss, m)
        r_out, r_o, r_i = w["r_out"], 0.5 * s["od"], 0.5 * s["id"]
        if not r_o < r_out:
            raise ValueError(f"string od {s['od']} does not fit the wall {w['diameter']} at {m} m")
        above.append({
            "top": a, "bottom": b, "length": b - a,
            "r_out": r_out, "r_o": r_o, "r_i": r_i,
            "A_wall": math.pi * r_out**2, "A_outer": math.pi * r_o**2,
            "A_bore": math.pi * r_i**2, "A_annulus": math.pi * (r_out**2 - r_o**2),
            "string_index": s["index"], "wall_index": ws.index(w),
        })
    below = []
    for j, w in enumerate(ws):
        a, b = max(w["top"], bit_depth), w["bottom"]
        if b - a > _TOL:
            below.append({"top": a, "bottom": b, "length": b - a, "r_out": w["r_out"],
                          "A_wall": math.pi * w["r_out"] ** 2, "wall_index": j})
    return above, below


# ----------------------------------------------------------------------------- steady swab
def steady_swab(wall, string, bit_depth, v_p, tau0, K, n, details=False):
    """Steady laminar closed-end swab/surge: change of the bottom-hole pressure (Pa).

    v_p: string velocity, UP-positive (trip out v_p > 0 gives a negative value, a swab; trip in
    v_p < 0 a positive surge).  HB mud tau = tau0 + K gdot^n (Pa, Pa s^n, -).

    Volume balance (closed bore).  The bit end is closed, so the bore mud moves rigidly with the
    string: the string is a solid body of cross-section A_outer(x) = pi r_o(x)^2 (steel plus
    trapped bore mud) translating at v_p.  Take the fixed control volume bounded by the hole
    wall, the hole bottom and the horizontal plane at depth x < bit_depth.  Its total volume is
    constant and is shared by mud (incompressible, rigid hole) and the string.  In a time dt the
    string moves up by v_p dt; the part of the string below x merely translates, so the string
    volume below x changes only by the slice crossing the plane:  dV_string/dt = -A_outer(x) v_p
    (independent of the sections below x).  Hence the mud volume below x grows at
    +A_outer(x) v_p, and mud can cross the plane only through the annulus (the bore is closed),
    whose up-positive flow Q(x) leaves the volume:  dV_mud/dt = -Q(x).  Therefore

        Q(x) = -A_outer(x) v_p = -pi r_o(x)^2 v_p.

    Below the bit there is no string and no relative motion of mud (steady, Q = 0 there).

    Pressure change.  In each interval of ``intervals`` (constant r_out, r_o) the steady
    fully developed flow gives a constant depth-positive gradient
        dpdx_k = concentric_moving_wall(Q_k, v_p, r_o_k, r_out_k, tau0, K, n)["dpdx"],
    and
        dp_bottom = sum_k dpdx_k * L_k      (entrance/exit effects at the steps neglected).
    The hydrostatic part is excluded.  With ``details=True`` returns ``(dp, rows)``; each row is
    the interval dict plus ``Q``, ``dpdx``, ``dp`` (= dpdx L), ``F_inner``, ``F_outer`` (N/m,
    up-positive drag per unit length on the pipe / hole wall) and ``drag_inner`` = F_inner L (N).
    """
    above, _ = intervals(wall, string, bit_depth)
    dp, rows = 0.0, []
    for iv in above:
        Q = -iv["A_outer"] * v_p
        r = _ea.concentric_moving_wall(Q, v_p, iv["r_o"], iv["r_out"], tau0, K, n, n_profile=3)
        d = r["dpdx"] * iv["length"]
        dp += d
        if details:
            row = dict(iv)
            row.update(Q=Q, dpdx=r["dpdx"], dp=d, F_inner=r["F_inner"], F_outer=r["F_outer"],
                       drag_inner=r["F_inner"] * iv["length"])
            rows.append(row)
    return (dp, rows) if details else dp


# ----------------------------------------------------------------------------- statics
def static_bottom_hole_pressure(TD, rho, g=9.81, p_top=1e5):
    """Hydrostatic pressure at depth TD (Pa, absolute if p_top is): p = p_top + rho g TD."""
    return p_top + rho * g * TD


def hook_load_buoyed(string, bit_depth, rho_mud, g=9.81, rho_p=7800.0, details=False):
    """Static buoyed hook load (N) of a string hanging freely in a vertical, mud-filled well.

        W_air  = sum_k mass_k L_k g                                (weight in air)
        V_tube = sum_k (pi/4)(od_k^2 - id_k^2) L_k                 (body-tube steel volume)
        hook   = W_air - rho_mud g V_tube

    Assumptions: bore full of the same mud as the annulus, both ends open (the mud column in the
    bore and the annulus balance, so the net buoyancy is Archimedes' on the displaced steel
    volume only); the steel volume is that of the plain body tube (tool joints / upsets that the
    linear mass includes are not counted as extra displaced volume).  Block weight, friction and
    dynamics are excluded.

    ``rho_p`` (steel density) is only used in the ``details=True`` dict, which also gives the
    buoyancy-factor form  W_air (1 - rho_mud/rho_p)  ("hook_bf"; equal to ``hook`` when
    mass_k = rho_p (pi/4)(od_k^2 - id_k^2)) and  V_steel_mass = sum mass_k L_k / rho_p.
    """
    ss = string_sections(string, bit_depth)
    W_air = sum(s["mass"] * s["length"] for s in ss) * g
    V_tube = sum(0.25 * math.pi * (s["od"] ** 2 - s["id"] ** 2) * s["length"] for s in ss)
    hook = W_air - rho_mud * g * V_tube
    if not details:
        return hook
    return {"hook": hook, "W_air": W_air, "V_tube": V_tube, "buoyancy": rho_mud * g * V_tube,
            "hook_bf": W_air * (1.0 - rho_mud / rho_p),
            "V_steel_mass": W_air / g / rho_p}


def annulus_volume(wall, string, bit_depth):
    """Annulus volume from 0 to the bit (m^3): sum_k (A_wall,k - A_outer,k) L_k
    = int_0^bit (pi r_out^2 - pi r_o^2) dx."""
    above, _ = intervals(wall, string, bit_depth)
    return sum(iv["A_annulus"] * iv["length"] for iv in above)


def bore_volume(string, bit_depth):
    """String bore volume (m^3): sum_k (pi/4) id_k^2 L_k."""
    return sum(0.25 * math.pi * s["id"] ** 2 * s["length"] for s in string_sections(string, bit_depth))


def below_bit_volume(wall, bit_depth):
    """Open volume between the bit and TD (m^3): int_bit^TD pi r_out(x)^2 dx (wall area only;
    bit/string volume ignored).  0 when bit_depth = TD."""
    total = 0.0
    for w in wall_sections(wall):
        a, b = max(w["top"], float(bit_depth)), w["bottom"]
        if b > a:
            total += math.pi * w["r_out"] ** 2 * (b - a)
    return total


# ----------------------------------------------------------------------------- acoustics
def uniform_quarter_wave_period(L, c):
    """Lowest-mode period of a uniform duct open (p = 0) at one end, closed at the other:
    k L = pi/2, omega = pi c / (2 L), T = 2 pi / omega = 4 L / c."""
    return 4.0 * L / c


def _p_top(omega, segs, c, rho, bottom, C):
    """Pressure at the top for unit bottom state (see ``annulus_first_mode_period``)."""
    omega = np.asarray(omega, dtype=float)
    k = omega / c
    if bottom == "closed":
        p = np.ones_like(omega)
        q = omega * C                       # Q_bot = j omega C p_bot  ->  q = omega C
    else:                                   # "open": p_bot = 0, Q_bot = j (q = 1)
        p = np.zeros_like(omega)
        q = np.ones_like(omega)
    for A, L in reversed(segs):             # propagate from the bottom segment upwards
        Z = rho * c / A
        cs, sn = np.cos(k * L), np.sin(k * L)
        p, q = cs * p - Z * sn * q, sn / Z * p + cs * q
    return p


def annulus_first_mode_period(areas_lengths, c, bottom="closed", bottom_compliance=None,
                              rho=None, details=False, points_per_quarter_wave=256):
    """Lowest acoustic mode of a lossless stepped duct; returns its period T = 2 pi / omega (s).

    ``areas_lengths``: segments from the TOP down, each ``(area_m2, length_m)``; one wave speed
    ``c`` (m/s) throughout; fluid density ``rho`` (kg/m^3; it cancels unless a bottom compliance
    is given, then it is required).

    Model: time-harmonic p(x) e^{j omega t}, volume velocity Q(x) e^{j omega t} DOWN-positive,
    k = omega / c, characteristic impedance Z = rho c / A.  In a segment the linear acoustic
    equations  j omega rho Q / A = -dp/dx,  j omega A p / (rho c^2) = -dQ/dx  give the ABCD
    (transfer) matrix from the lower end (x = L) to the upper end (x = 0):

        [p(0)]   [ cos kL       j Z sin kL ] [p(L)]
        [Q(0)] = [ j sin kL / Z  cos kL    ] [Q(L)] ,

    and the whole duct is M = M_1 M_2 ... M_N (top segment first), with pressure and volume
    velocity continuous at the steps (plane-wave, no end corrections).  Writing Q = j q makes
    everything real:  p(0) = cos kL p(L) - Z sin kL q(L),  q(0) = sin kL / Z p(L) + cos kL q(L).

    Boundary conditions: top open to the atmosphere, p(0) = 0.  Bottom:
      * ``"closed"``: Q_bot = 0 (rigid end), or with ``bottom_compliance`` C (m^3/Pa; a lumped
        volume V of bulk modulus beta at the bottom end, C = V / beta): the flow INTO the
        lumped volume compresses it, Q_bot = +C dp_bot/dt  ->  Q_bot = j omega C p_bot
        (q_bot = omega C).  C = 0 is the rigid end; the mode then is a Helmholtz-like resonator
        for large C (omega^2 -> A / (rho L C) for a uniform duct).
      * ``"open"``: p_bot = 0 (no compliance allowed).
    Characteristic function (bottom state (p, q) = (1, omega C) closed or (0, 1) open):
        F(omega) = p_top(omega) = 0.
    Uniform closed duct: F = cos kL - Z omega C sin kL (C = 0: kL = pi/2, T = 4L/c); two
    segments, closed, C = 0:  F = cos kL1 cos kL2 - (A2/A1) sin kL1 sin kL2, i.e.
    A2 tan kL1 tan kL2 = A1.

    Root: F is scanned on a uniform omega grid (``points_per_quarter_wave`` points per
    pi c / (2 L_total)), starting at omega = 0 (closed, F = 1) or just above it (open, where
    F(0) = 0 is the trivial static solution), up to 1000 such units; the first sign change is
    refined by brentq.  ``details=True`` returns a dict ``omega, period, frequency_hz, F_scale``
    instead of the period.
    """
    segs = [(float(A), float(L)) for A, L in areas_lengths]
    if not segs or any(not (A > 0.0 and L > 0.0) for A, L in segs):
        raise ValueError("segments need area > 0 and length > 0")
    if bottom not in ("closed", "open"):
        raise ValueError("bottom must be 'closed' or 'open'")
    C = 0.0 if bottom_compliance is None else float(bottom_compliance)
    if C < 0.0:
        raise ValueError("bottom_compliance must be >= 0")
    if bottom == "open" and C != 0.0:
        raise ValueError("bottom_compliance only with bottom='closed'")
    if C != 0.0 and rho is None:
        raise ValueError("rho is required with a bottom compliance")
    rho_eff = 1.0 if rho is None else float(rho)
    L_tot = sum(L for _, L in segs)
    unit = 0.5 * math.pi * c / L_tot
    dw = unit / points_per_quarter_wave

    def F(w):
        return float(_p_top(np.array([w]), segs, c, rho_eff, bottom, C)[0])

    start = 0.0 if bottom == "closed" else 1e-6 * dw
    chunk = 8 * points_per_quarter_wave
    lo = start
    for _ in range(int(1000 * points_per_quarter_wave / chunk) + 1):
        w = lo + dw * np.arange(chunk + 1)
        f = _p_top(w, segs, c, rho_eff, bottom, C)
        hit = np.nonzero((f[:-1] * f[1:] <= 0.0) & (f[1:] != f[:-1]))[0]
        hit = [i for i in hit if not (f[i] == 0.0 and w[i] == start)]
        if hit:
            i = hit[0]
            a, b = w[i], w[i + 1]
            if f[i] == 0.0:
                om = a
            elif f[i + 1] == 0.0:
                om = b
            else:
                om = brentq(F, a, b, xtol=1e-15 * b, rtol=4.0 * np.finfo(float).eps, maxiter=200)
            T = 2.0 * math.pi / om
            if details:
                return {"omega": om, "period": T, "frequency_hz": om / (2.0 * math.pi),
                        "F_scale": float(np.max(np.abs(f)))}
            return T
        lo = w[-1]
    raise RuntimeError("no acoustic root found in the scanned range")


def annulus_segments(wall, string, bit_depth, below_bit=False):
    """``(area_m2, length_m)`` list of the annulus from depth 0 down to the bit (top first) for
    ``annulus_first_mode_period``: area = A_wall - A_outer = pi (r_out^2 - r_o^2) per interval
    of ``intervals``.  ``below_bit=True`` appends the below-bit pieces (area A_wall = pi r_out^2)
    down to TD."""
    above, below = intervals(wall, string, bit_depth)
    segs = [(iv["A_annulus"], iv["length"]) for iv in above]
    if below_bit:
        segs += [(iv["A_wall"], iv["length"]) for iv in below]
    return segs
