"""Exact steady laminar Herschel-Bulkley flow in a concentric annulus (numpy/scipy, test only).

Independent reference: no jaxtrip imports, no Poiseuille/Couette superposition, no tables.

Model
-----
Herschel-Bulkley (HB) fluid, tau = sign(gdot) (tau0 + K |gdot|^n) where |tau| >= tau0,
gdot = 0 (rigid plug) where |tau| < tau0.  Steady, fully developed, laminar axial flow between an
inner pipe of outer radius r_i moving axially at v_p and a fixed outer wall of radius r_o.

Coordinates / signs (used everywhere in this module):
  * z is UP-positive.  Velocities u, v_p and the volume flow Q are up-positive.
  * tau(r) = tau_rz, the axial (z) stress exerted across a cylinder of radius r by the fluid
    outside it on the fluid inside it; HB law: tau = sign(du/dr) (tau0 + K |du/dr|^n).
  * Axial momentum (dynamic pressure only, hydrostatic rho g removed):
        (1/r) d(r tau)/dr = G,   G = dp/dz (up-positive gradient)  =>  tau(r) = G r / 2 + C / r.
  * Depth x = -z is DOWN-positive; the returned ``dpdx`` = dp/dx = -G (Pa/m).
    ``dpdx < 0`` means the (frictional) pressure falls with depth: the bottom-hole pressure is
    lower than static (swab).  Pulling a closed-end string up (v_p > 0, Q = -A_outer v_p < 0,
    mud flows down the annulus) gives dpdx < 0.
  * ``tau_inner`` = +tau(r_i): up-positive shear stress of the fluid on the inner pipe;
    ``F_inner`` = 2 pi r_i tau(r_i) (N/m, up-positive force per unit length on the pipe).
    ``F_outer`` = -2 pi r_o tau(r_o) (N/m, up-positive force per unit length on the hole wall).
  * Force balance (exact by construction of tau(r)):
        F_inner + F_outer = -A_annulus G = A_annulus dpdx.
    The non-trivial check is the energy balance computed by independent quadrature:
        dissipation  int 2 pi r tau gdot dr = -F_inner v_p - G Q   (>= 0).

Solution method: for given G the integration constant C is found from u(r_o) = 0
(int_{r_i}^{r_o} du/dr dr = -v_p, monotone in C, brentq); G is then found from the net flow
Q = -pi r_i^2 v_p - pi int r^2 (du/dr) dr (integration by parts of int 2 pi r u dr; monotone
in G, brentq).  Quadrature: the gap is split at the roots of tau(r) = +-tau0 and tau(r) = 0
(edges of plug zones; the stress need not change sign in the gap), and each piece uses
Gauss-Legendre with a quintic end-clustering map so the algebraic yield-point singularities
(gdot ~ (|tau|-tau0)^(1/n)) are integrated to ~1e-12 relative.

Friction-factor correlations
----------------------------
* ``dodge_metzner_f``: Dodge, D.W. & Metzner, A.B. (1959), "Turbulent flow of non-Newtonian
  systems", AIChE Journal 5(2), 189-204, eq. for smooth pipes:
      1/sqrt(f) = (4.0 / n^0.75) log10(Re f^(1 - n/2)) - 0.4 / n^1.2,
  f = Fanning friction factor, Re = Metzner-Reed generalised Reynolds number.  Solved exactly
  by root finding in x = 1/sqrt(f) (the residual is strictly monotone in x).
* ``api13d_f``: API RP 13D, "Rheology and Hydraulics of Oil-well Drilling Fluids", 6th ed.
  (2010), friction-factor blend:
      f_lam = 16/Re, f_trans = 16 Re/(3470 - 1370 n)^2, f_turb = a/Re^b,
      a = (log10 n + 3.93)/50, b = (1.75 - log10 n)/7,
      f_partial = (f_trans^-8 + f_turb^-8)^(-1/8),  f = (f_partial^12 + f_lam^12)^(1/12).
The generalised Reynolds number used in the demo is Re = 8 rho u^2 / tau_w (equals the
Metzner-Reed Re for laminar power-law flow, and gives f_lam = 2 tau_w/(rho u^2) = 16/Re).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

__all__ = [
    "concentric_moving_wall",
    "concentric_fixed_wall_mean_velocity",
    "slot_moving_wall",
    "pipe_hb_mean_velocity",
    "dodge_metzner_f",
    "api13d_f",
    "steady_swab_concentric",
    "newtonian_concentric_Q",
    "newtonian_couette_Q",
    "buckingham_reiner_hb_mean_velocity",
    "slot_hb_fixed_wall_mean_velocity",
]

# ----------------------------------------------------------------------------- quadrature
_NQ = 64
_T, _W = np.polynomial.legendre.leggauss(_NQ)
_T = 0.5 * (_T + 1.0)
_W = 0.5 * _W
# quintic map s(t) = t^3 (10 - 15 t + 6 t^2): s' = 30 t^2 (1-t)^2 clusters nodes at both ends
_S = _T**3 * (10.0 - 15.0 * _T + 6.0 * _T**2)
_DS = 30.0 * _T**2 * (1.0 - _T) ** 2 * _W


def _nodes(a, b, breaks=()):
    """Quadrature nodes/weights on [a, b], split at the interior ``breaks``."""
    pts = [a] + sorted(x for x in breaks if a < x < b) + [b]
    xs, ws = [], []
    for lo, hi in zip(pts[:-1], pts[1:]):
        if hi > lo:
            xs.append(lo + (hi - lo) * _S)
            ws.append((hi - lo) * _DS)
    if not xs:
        return np.zeros(0), np.zeros(0)
    return np.concatenate(xs), np.concatenate(ws)


def _gdot(tau, tau0, K, n):
    """HB shear rate for a given stress (0 inside plug zones)."""
    return np.sign(tau) * (np.maximum(np.abs(tau) - tau0, 0.0) / K) ** (1.0 / n)


def _expand_bracket(f, x0, step, increasing, max_iter=200):
    """Find [lo, hi] with f(lo) <= 0 <= f(hi) (increasing) or f(lo) >= 0 >= f(hi)."""
    sgn = 1.0 if increasing else -1.0
    lo, hi = x0 - step, x0 + step
    flo, fhi = sgn * f(lo), sgn * f(hi)
    for _ in range(max_iter):
        if flo <= 0.0 <= fhi:
            return lo, hi
        step *= 2.0
        if flo > 0.0:
            lo = x0 - step
            flo = sgn * f(lo)
        if fhi < 0.0:
            hi = x0 + step
            fhi = sgn * f(hi)
    raise RuntimeError("could not bracket root")


def _root(f, lo, hi, scale):
    flo, fhi = f(lo), f(hi)
    if flo == 0.0:
        return lo
    if fhi == 0.0:
        return hi
    return brentq(f, lo, hi, xtol=1e-15 * max(scale, 1e-300), rtol=4.0 * np.finfo(float).eps,
                  maxiter=500)


# ----------------------------------------------------------------------------- annulus
def _ann_breaks(G, C, tau0, r_i, r_o):
    """Radii in (r_i, r_o) where tau = G r/2 + C/r equals +tau0, -tau0 or 0."""
    out = []
    for s in {tau0, -tau0, 0.0}:
        # G r^2 / 2 - s r + C = 0
        if G == 0.0:
            if s != 0.0:
                out.append(C / s)
            continue
        a, b, c = 0.5 * G, -s, C
        disc = b * b - 4.0 * a * c
        if disc < 0.0:
            continue
        sq = math.sqrt(disc)
        q = -0.5 * (b + math.copysign(sq, b))   # numerically stable quadratic roots
        roots = [q / a, c / q] if q != 0.0 else [0.0]
        out += roots
    return [x for x in out if r_i < x < r_o]


def _ann_integrals(G, C, r_i, r_o, tau0, K, n):
    r, w = _nodes(r_i, r_o, _ann_breaks(G, C, tau0, r_i, r_o))
    g = _gdot(0.5 * G * r + C / r, tau0, K, n)
    return np.dot(w, g), np.dot(w, r * r * g)


def _ann_C_for_G(G, v_p, r_i, r_o, tau0, K, n, S):
    def e1(C):
        return _ann_integrals(G, C, r_i, r_o, tau0, K, n)[0] + v_p
    rm2 = 0.5 * (r_i**2 + r_o**2)
    x0 = -0.5 * G * rm2
    step = S * r_o + abs(G) * rm2
    lo, hi = _expand_bracket(e1, x0, step, increasing=True)
    return _root(e1, lo, hi, step)


def _ann_Q(G, C, v_p, r_i, r_o, tau0, K, n):
    return -math.pi * r_i**2 * v_p - math.pi * _ann_integrals(G, C, r_i, r_o, tau0, K, n)[1]


def _ann_u(r_eval, G, C, v_p, r_i, r_o, tau0, K, n):
    """u(r) = v_p + int_{r_i}^{r} gdot dr, each point by its own split quadrature."""
    brk = _ann_breaks(G, C, tau0, r_i, r_o)
    u = np.empty(len(r_eval))
    for k, rk in enumerate(r_eval):
        x, w = _nodes(r_i, rk, brk)
        u[k] = v_p + (np.dot(w, _gdot(0.5 * G * x + C / x, tau0, K, n)) if len(x) else 0.0)
    return u


def _ann_result(G, C, Q, v_p, r_i, r_o, tau0, K, n, n_profile):
    A = math.pi * (r_o**2 - r_i**2)
    tau_i = 0.5 * G * r_i + C / r_i
    tau_o = 0.5 * G * r_o + C / r_o
    F_in = 2.0 * math.pi * r_i * tau_i
    F_out = -2.0 * math.pi * r_o * tau_o
    # independent checks by separate quadratures
    brk = _ann_breaks(G, C, tau0, r_i, r_o)
    xq, wq = _nodes(r_i, r_o, brk)
    tq = 0.5 * G * xq + C / xq
    diss = 2.0 * math.pi * np.dot(wq, xq * tq * _gdot(tq, tau0, K, n))
    uq = _ann_u(xq, G, C, v_p, r_i, r_o, tau0, K, n)
    Q_direct = 2.0 * math.pi * np.dot(wq, xq * uq)
    u_wall_o = _ann_u([r_o], G, C, v_p, r_i, r_o, tau0, K, n)[0]
    r_prof = np.linspace(r_i, r_o, n_profile)
    u_prof = _ann_u(r_prof, G, C, v_p, r_i, r_o, tau0, K, n)
    tau_prof = 0.5 * G * r_prof + C / r_prof
    return {
        "dpdx": -G,                      # Pa/m, x = depth (down-positive)
        "dpdz": G,                       # Pa/m, z up-positive
        "C": C,
        "Q": Q,
        "U_mean": Q / A,
        "A_annulus": A,
        "tau_inner": tau_i,
        "tau_outer": -tau_o,             # up-positive stress of the fluid on the hole wall
        "F_inner": F_in,
        "F_outer": F_out,
        "force_balance_residual": (F_in + F_out - A * (-G)) / max(abs(F_in) + abs(F_out), 1e-300),
        "dissipation": diss,
        "energy_balance_residual": (diss - (-F_in * v_p - G * Q))
        / max(abs(diss), abs(F_in * v_p) + abs(G * Q), 1e-300),
        "Q_direct": Q_direct,
        "u_outer_wall": u_wall_o,
        "plug_edges": sorted(x for x in brk),
        "r": r_prof,
        "u": u_prof,
        "tau": tau_prof,
        "plug": np.abs(tau_prof) < tau0,
    }


def concentric_moving_wall(Q, v_p, r_i, r_o, tau0, K, n, n_profile=201):
    """Exact steady laminar HB flow in a concentric annulus with a moving inner wall.

    Q: net annular volume flow (m^3/s, up-positive); v_p: inner-pipe velocity (m/s, up-pos.);
    r_i: pipe outer radius; r_o: hole radius (m); tau0 (Pa), K (Pa s^n), n: HB parameters.
    Returns a dict (see module docstring for signs): dpdx (Pa/m, depth-positive gradient),
    dpdz, tau_inner, F_inner, F_outer (N/m, up-positive), C, U_mean, r/u/tau/plug profile
    arrays and self-check residuals (force_balance_residual, energy_balance_residual,
    Q_direct = int 2 pi r u dr, u_outer_wall).
    """
    if not (0.0 < r_i < r_o):
        raise ValueError("need 0 < r_i < r_o")
    h = r_o - r_i
    A = math.pi * (r_o**2 - r_i**2)
    S = tau0 + K * ((abs(v_p) + abs(Q) / A) / h) ** n + 1e-12
    if Q == 0.0 and v_p == 0.0:
        return _ann_result(0.0, 0.0, 0.0, 0.0, r_i, r_o, tau0, K, n, n_profile)

    cache = {}

    def e2(G):
        C = _ann_C_for_G(G, v_p, r_i, r_o, tau0, K, n, S)
        cache[G] = C
        return _ann_Q(G, C, v_p, r_i, r_o, tau0, K, n) - Q

    Gs = S / h
    lo, hi = _expand_bracket(e2, 0.0, Gs, increasing=False)
    G = _root(e2, lo, hi, Gs)
    C = cache[G] if G in cache else _ann_C_for_G(G, v_p, r_i, r_o, tau0, K, n, S)
    return _ann_result(G, C, Q, v_p, r_i, r_o, tau0, K, n, n_profile)


def concentric_fixed_wall_mean_velocity(dpdx, r_i, r_o, tau0, K, n, *, tau_w=None):
    """Fixed-wall (v_p = 0) concentric HB annulus flow for a given pressure gradient.

    dpdx: Pa/m, depth-positive (dpdx < 0: pressure falls with depth, drives flow DOWN, U < 0).
    Alternatively give ``tau_w`` = mean wall stress A |dpdx| / (2 pi (r_i + r_o)) =
    |dpdx| (r_o - r_i)/2 with sign = sign of the resulting flow (tau_w > 0 -> U > 0 up, i.e.
    dpdx = 2 tau_w/(r_o - r_i) > 0); dpdx is then ignored.  Returns dict(U_mean (m/s, up-positive), Q, dpdx, C, r, u).
    """
    if tau_w is not None:
        dpdx = 2.0 * tau_w / (r_o - r_i)
    G = -dpdx
    h = r_o - r_i
    S = tau0 + abs(G) * h + K * 1e-12 + 1e-12
    if G == 0.0:
        C = 0.0
    else:
        C = _ann_C_for_G(G, 0.0, r_i, r_o, tau0, K, n, S)
    Q = _ann_Q(G, C, 0.0, r_i, r_o, tau0, K, n)
    A = math.pi * (r_o**2 - r_i**2)
    r = np.linspace(r_i, r_o, 201)
    u = _ann_u(r, G, C, 0.0, r_i, r_o, tau0, K, n)
    return {"U_mean": Q / A, "Q": Q, "dpdx": dpdx, "C": C, "r": r, "u": u}


# ----------------------------------------------------------------------------- plane slot
def _slot_breaks(G, C, tau0, h):
    if G == 0.0:
        return []
    return [y for y in ((s - C) / G for s in (tau0, -tau0, 0.0)) if 0.0 < y < h]


def _slot_integrals(G, C, h, tau0, K, n):
    y, w = _nodes(0.0, h, _slot_breaks(G, C, tau0, h))
    g = _gdot(G * y + C, tau0, K, n)
    return np.dot(w, g), np.dot(w, y * g)


def slot_moving_wall(q, v_p, h, tau0, K, n):
    """Plane HB Couette-Poiseuille slot of gap h: wall y=0 moves at v_p, y=h fixed.

    q: flow per unit width (m^2/s, up-positive).  tau(y) = G y + C, G = dp/dz (up).
    Returns dict(dpdx=-G, dpdz=G, C, tau_moving=C (stress of fluid on moving wall, up-pos.),
    tau_fixed=-(G h + C)).
    """
    S = tau0 + K * ((abs(v_p) + abs(q) / h) / h) ** n + 1e-12

    def C_for(G):
        def e1(C):
            return _slot_integrals(G, C, h, tau0, K, n)[0] + v_p
        x0 = -0.5 * G * h
        step = S + abs(G) * h
        lo, hi = _expand_bracket(e1, x0, step, increasing=True)
        return _root(e1, lo, hi, step)

    def e2(G):
        return -_slot_integrals(G, C_for(G), h, tau0, K, n)[1] - q

    if q == 0.0 and v_p == 0.0:
        G = 0.0
    else:
        lo, hi = _expand_bracket(e2, 0.0, S / h, increasing=False)
        G = _root(e2, lo, hi, S / h)
    C = C_for(G)
    return {"dpdx": -G, "dpdz": G, "C": C, "tau_moving": C, "tau_fixed": -(G * h + C)}


# ----------------------------------------------------------------------------- pipe
def pipe_hb_mean_velocity(tau_w, R, tau0, K, n):
    """Mean velocity of laminar HB pipe flow for wall stress tau_w (sign = flow direction).

    Computed by numerically integrating the velocity profile u(r) = int_r^R gdot(tau_w s/R) ds
    (plug r < R tau0/|tau_w| handled by splitting), U = (2/R^2) int_0^R r u dr.
    """
    tw = abs(tau_w)
    if tw <= tau0:
        return 0.0
    rp = R * tau0 / tw

    def u_at(r):
        a = max(r, rp)
        s, w = _nodes(a, R)
        return np.dot(w, _gdot(tw * s / R, tau0, K, n))

    u_plug = u_at(rp)
    r, w = _nodes(rp, R)
    ur = np.array([u_at(x) for x in r])
    Q_over_pi = u_plug * rp**2 + 2.0 * np.dot(w, r * ur)
    return math.copysign(Q_over_pi / R**2, tau_w)


# ----------------------------------------------------------------------------- closed forms
def newtonian_concentric_Q(dpdx, r_i, r_o, mu):
    """Newtonian fixed-wall concentric annulus, Q up-positive: Q = pi G'/(8 mu)[...], G' = dpdx
    (a depth-positive gradient dpdx > 0 means pressure rises downwards -> drives flow UP)."""
    return math.pi * dpdx / (8.0 * mu) * (r_o**4 - r_i**4 - (r_o**2 - r_i**2) ** 2
                                           / math.log(r_o / r_i))


def newtonian_couette_Q(v_p, r_i, r_o):
    """Q of the log profile u = v_p ln(r_o/r)/ln(r_o/r_i) (no pressure gradient)."""
    L = math.log(r_o / r_i)
    return 2.0 * math.pi * v_p * ((r_o**2 - r_i**2) / (4.0 * L) - 0.5 * r_i**2)


def buckingham_reiner_hb_mean_velocity(tau_w, R, tau0, K, n):
    """Closed-form HB pipe mean velocity (Buckingham-Reiner generalised to HB)."""
    tw = abs(tau_w)
    if tw <= tau0:
        return 0.0
    m = 1.0 + 1.0 / n
    phi = tau0 / tw
    return math.copysign(R * (tw / K) ** (1.0 / n) / m * (1.0 - phi) ** m
                         * (1.0 - 2.0 * (1.0 - phi) ** 2 / (m + 2.0)
                            - 2.0 * phi * (1.0 - phi) / (m + 1.0)), tau_w)


def slot_hb_fixed_wall_mean_velocity(tau_w, h, tau0, K, n):
    """Closed-form HB plane-slot (gap h, half gap b) mean velocity, both walls fixed:
    U = b (tau_w/K)^(1/n) (1-phi)^m [(1-phi)/(m+1) + phi/m], m = 1 + 1/n, phi = tau0/tau_w."""
    tw = abs(tau_w)
    if tw <= tau0:
        return 0.0
    m = 1.0 + 1.0 / n
    phi = tau0 / tw
    b = 0.5 * h
    return math.copysign(b * (tw / K) ** (1.0 / n) * (1.0 - phi) ** m
                         * ((1.0 - phi) / (m + 1.0) + phi / m), tau_w)


# ----------------------------------------------------------------------------- friction
def dodge_metzner_f(Re, n):
    """Fanning f from the implicit Dodge-Metzner (1959) equation (exact root)."""
    A = 4.0 / n**0.75
    B = 0.4 / n**1.2
    L = math.log10(Re)

    def F(x):  # x = 1/sqrt(f);  Re f^(1-n/2) = Re x^-(2-n)
        return x - A * (L - (2.0 - n) * math.log10(x)) + B

    x = brentq(F, 1e-8, 1e8, xtol=1e-15, rtol=4.0 * np.finfo(float).eps)
    return 1.0 / (x * x)


def api13d_f(Re, n):
    """API RP 13D (2010) laminar/transition/turbulent Fanning friction-factor blend."""
    f_lam = 16.0 / Re
    f_trans = 16.0 * Re / (3470.0 - 1370.0 * n) ** 2
    a = (math.log10(n) + 3.93) / 50.0
    b = (1.75 - math.log10(n)) / 7.0
    f_turb = a / Re**b
    f_partial = (f_trans**-8 + f_turb**-8) ** (-1.0 / 8.0)
    return (f_partial**12 + f_lam**12) ** (1.0 / 12.0)


# ----------------------------------------------------------------------------- swab
def steady_swab_concentric(L_pipe, L_bha, r_w, r_o_pipe, r_o_bha, v_p, tau0, K, n,
                           details=False, casing=None):
    """Steady laminar HB bottom-hole pressure change (Pa) of tripping a closed-end string.

    v_p up-positive (trip out > 0).  In each section the annulus carries
    Q = -pi r_o_section^2 v_p (all displaced mud flows through the annulus); the pressure
    change at the bottom is sum(dpdx_section * L_section), dpdx depth-positive, so a trip out
    (swab) gives a negative value.  With details=True returns (dp, {"pipe": res, "bha": res}).
    ``casing = (L_cased, r_c)``: the top L_cased of the pipe section lies in a casing of inner
    radius r_c (a third section, "cased", outer wall r_c instead of r_w; 0 < L_cased <= L_pipe).
    """
    sections = [("pipe", L_pipe, r_o_pipe, r_w), ("bha", L_bha, r_o_bha, r_w)]
    if casing is not None:
        L_c, r_c = casing
        sections = [("cased", L_c, r_o_pipe, r_c), ("pipe", L_pipe - L_c, r_o_pipe, r_w), sections[1]]
    res = {}
    dp = 0.0
    for name, L, ro, r_out in sections:
        r = concentric_moving_wall(-math.pi * ro**2 * v_p, v_p, ro, r_out, tau0, K, n,
                                   n_profile=3)
        res[name] = r
        dp += r["dpdx"] * L
    return (dp, res) if details else dp


# ----------------------------------------------------------------------------- demo
def _default_well():
    A_w = 3.66e-2
    A_o = 9.4e-3 + 30.0 / 7800.0
    A_bit = 9.4e-3 + 12000.0 / (7800.0 * 100.0)
    return {
        "r_w": math.sqrt(A_w / math.pi),
        "r_o_pipe": math.sqrt(A_o / math.pi),
        "r_o_bha": math.sqrt(A_bit / math.pi),
        "tau0": 5.0, "K": 0.2, "n": 0.7, "rho": 1060.0,
    }


if __name__ == "__main__":
    w = _default_well()
    r_w, rp, rb = w["r_w"], w["r_o_pipe"], w["r_o_bha"]
    hb = (w["tau0"], w["K"], w["n"])
    rho = w["rho"]
    print(f"r_w = {r_w:.5f} m, r_o_pipe = {rp:.5f} m, r_o_bha = {rb:.5f} m")
    print(f"A_ann pipe = {math.pi*(r_w**2-rp**2):.5e} m^2, A_ann BHA = {math.pi*(r_w**2-rb**2):.5e} m^2")
    print("\nSteady concentric HB swab (bar), closed-end string, bottom-hole change:")
    print(f"{'L_d':>6} {'L_bha':>6} " + " ".join(f"{'v=' + str(v):>10}" for v in (0.5, 1.0, 1.5)))
    for L_d in (1600.0, 3000.0):
        for L_b in (100.0, 300.0):
            vals = [steady_swab_concentric(L_d - L_b, L_b, r_w, rp, rb, v, *hb) / 1e5
                    for v in (0.5, 1.0, 1.5)]
            print(f"{L_d:6.0f} {L_b:6.0f} " + " ".join(f"{x:10.4f}" for x in vals))

    print("\nSection results at v_p = 0.5/1/1.5 m/s (trip out):")
    for name, ro in (("pipe", rp), ("BHA", rb)):
        A_a = math.pi * (r_w**2 - ro**2)
        for v in (0.5, 1.0, 1.5):
            Q = -math.pi * ro**2 * v
            r = concentric_moving_wall(Q, v, ro, r_w, *hb, n_profile=3)
            tw = A_a * abs(r["dpdx"]) / (2.0 * math.pi * (r_w + ro))
            u = abs(Q) / A_a
            Re = 8.0 * rho * u**2 / tw
            share = r["F_inner"] / (r["F_inner"] + r["F_outer"])
            print(f"  {name:4s} v={v:3.1f}: dpdx={r['dpdx']:10.3f} Pa/m  F_inner={r['F_inner']:9.3f} N/m"
                  f"  F_outer={r['F_outer']:9.3f} N/m  inner share={share:6.3f}"
                  f"  |u|={u:6.3f} m/s  tau_w_mean={tw:7.3f} Pa  Re={Re:8.1f}"
                  f"  [res: F {r['force_balance_residual']:.1e}, E {r['energy_balance_residual']:.1e},"
                  f" Q {abs(r['Q_direct']/Q-1):.1e}, u(r_o) {r['u_outer_wall']:.1e}]")

    print("\nFanning friction factor: Dodge-Metzner (1959) vs API RP 13D (2010)")
    print(f"{'n':>5} {'Re':>7} {'DM':>10} {'API':>10} {'API/DM':>8}")
    for nn in (0.5, 0.7, 1.0):
        for Re in (3000.0, 10000.0, 50000.0):
            fd, fa = dodge_metzner_f(Re, nn), api13d_f(Re, nn)
            print(f"{nn:5.2f} {Re:7.0f} {fd:10.6f} {fa:10.6f} {fa/fd:8.4f}")
