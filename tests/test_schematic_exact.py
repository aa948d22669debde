"""Checks of the independent well-schematic reference (tests/schematic_exact.py) against closed
forms and hand numbers.  Pure numpy/scipy; fast."""
import math
import os
import sys

import pytest
from scipy.optimize import brentq

sys.path.insert(0, os.path.dirname(__file__))
import exact_annulus as ea  # noqa: E402
import schematic_exact as se  # noqa: E402

HB = (5.0, 0.2, 0.7)          # tau0 (Pa), K (Pa s^n), n
MU = 0.03                     # Pa s, Newtonian


# ----------------------------------------------------------------------------- acoustics
@pytest.mark.parametrize("L,c", [(1000.0, 1400.0), (3725.5, 1212.0)])
def test_uniform_duct_quarter_wave(L, c):
    T = se.annulus_first_mode_period([(0.03, L)], c)
    assert se.uniform_quarter_wave_period(L, c) == 4.0 * L / c
    assert abs(T / (4.0 * L / c) - 1.0) < 1e-6
    # splitting the same duct into equal-area pieces changes nothing
    T3 = se.annulus_first_mode_period([(0.03, 0.2 * L), (0.03, 0.5 * L), (0.03, 0.3 * L)], c)
    assert abs(T3 / (4.0 * L / c) - 1.0) < 1e-6
    # open bottom: half-wave, k L = pi, T = 2 L / c
    To = se.annulus_first_mode_period([(0.03, L)], c, bottom="open")
    assert abs(To / (2.0 * L / c) - 1.0) < 1e-6


def _two_segment_closed_form(A1, L1, A2, L2, c):
    """Lowest root of the stepped quarter-wave resonator, derived independently.

    Momentum j omega rho Q / A = -dp/dx gives Q = (j / (k Z)) dp/dx, Z = rho c / A (Q down-pos.).
    Segment 2 (closed bottom, Q = 0 at x = L1 + L2):  p = P cos(k (L1 + L2 - x)),
    Q = j (P / Z2) sin(k (L1 + L2 - x)); at the step x = L1: p = P cos kL2, Q = j (P / Z2) sin kL2.
    Segment 1 with p(0) = 0:  p = B sin kx,  Q = (j B / Z1) cos kx.
    Continuity of p and Q at x = L1:
        B sin kL1 = P cos kL2,   (B / Z1) cos kL1 = (P / Z2) sin kL2
    Dividing:  Z1 tan kL1 = Z2 cot kL2  ->  tan kL1 tan kL2 = Z2 / Z1 = A1 / A2, i.e.
        A2 tan(k L1) tan(k L2) = A1.
    On 0 < k < pi / (2 max(L1, L2)) the left side rises from 0 to infinity, so there is exactly
    one root there, and it is the lowest (below it cos cos > (A2/A1) sin sin > 0).
    """
    def h(k):
        return A2 * math.tan(k * L1) * math.tan(k * L2) - A1
    k_hi = 0.5 * math.pi / max(L1, L2)
    k = brentq(h, 1e-12 * k_hi, k_hi * (1.0 - 1e-12), xtol=1e-16, rtol=1e-15)
    return k, h


@pytest.mark.parametrize("A1,L1,A2,L2", [(0.25, 500.0, 0.03, 2500.0),
                                         (0.03, 1500.0, 0.12, 800.0),
                                         (0.05, 300.0, 0.05, 700.0)])
def test_two_segment_stepped_resonator(A1, L1, A2, L2):
    c = 1300.0
    res = se.annulus_first_mode_period([(A1, L1), (A2, L2)], c, details=True)
    k = res["omega"] / c
    # the root satisfies the closed-form condition A2 tan kL1 tan kL2 = A1 (both cot-forms)
    assert A2 * math.tan(k * L1) * math.tan(k * L2) == pytest.approx(A1, rel=1e-8)
    assert math.cos(k * L1) * math.cos(k * L2) == pytest.approx(
        (A2 / A1) * math.sin(k * L1) * math.sin(k * L2), rel=1e-8)
    k_ref, _ = _two_segment_closed_form(A1, L1, A2, L2, c)
    assert k == pytest.approx(k_ref, rel=1e-10)
    assert res["period"] == pytest.approx(2.0 * math.pi / (k_ref * c), rel=1e-10)


def test_step_direction():
    """Tan condition: tan a tan b = A1/A2 with a + b = k L.  At k L = pi/2 the product is 1
    (b = pi/2 - a) and it increases with k, so A1 > A2 (wide on top of narrow: riser over a
    cased annulus) needs k L > pi/2: the period is SHORTER than 4 L / c; a narrow top over a wide
    bottom gives a LONGER period."""
    c, L1, L2 = 1300.0, 500.0, 2500.0
    T4 = se.uniform_quarter_wave_period(L1 + L2, c)
    T_wide_top = se.annulus_first_mode_period([(0.25, L1), (0.03, L2)], c)
    T_narrow_top = se.annulus_first_mode_period([(0.03, L1), (0.25, L2)], c)
    assert T_wide_top < 0.97 * T4
    assert T_narrow_top > 1.03 * T4


def test_bottom_compliance():
    """Uniform duct, lumped compliance C at the closed bottom (Q_bot = C dp/dt, Q down-pos.):
    cos kL - Z omega C sin kL = 0, Z = rho c / A  ->  A cot kL = rho c omega C; period longer
    than 4 L / c; large C tends to the Helmholtz value omega^2 = A / (rho L C)."""
    A, L, c, rho = 0.03, 2000.0, 1300.0, 1200.0
    beta = rho * c**2
    for V in (0.5, 5.0, 50.0):
        C = V / beta
        w = se.annulus_first_mode_period([(A, L)], c, bottom_compliance=C, rho=rho,
                                         details=True)["omega"]
        k = w / c
        assert 0.0 < k * L < 0.5 * math.pi
        assert A * math.cos(k * L) == pytest.approx(rho * c * w * C * math.sin(k * L), rel=1e-9)
    C = 1e4 * A * L / beta                 # lumped volume 1e4 x the duct volume
    w = se.annulus_first_mode_period([(A, L)], c, bottom_compliance=C, rho=rho,
                                     details=True)["omega"]
    assert w == pytest.approx(math.sqrt(A / (rho * L * C)), rel=1e-4)
    assert se.annulus_first_mode_period([(A, L)], c, bottom_compliance=1e-9, rho=rho) > 4 * L / c
    with pytest.raises(ValueError):
        se.annulus_first_mode_period([(A, L)], c, bottom_compliance=1e-9)   # rho missing


# ----------------------------------------------------------------------------- geometry
WALL = [(500.0, 0.5), (1000.0, 0.3), (1200.0, 0.25)]          # riser, casing, open hole; TD 1200
STRING = [{"length": 100.0, "od": 0.2, "id": 0.1, "mass": 180.0},   # BHA at the bit
          {"length": None, "od": 0.12, "id": 0.1, "mass": 30.0}]    # drill pipe to surface
BIT = 1000.0


def test_intervals_and_segments():
    above, below = se.intervals(WALL, STRING, BIT)
    assert [(iv["top"], iv["bottom"]) for iv in above] == [(0.0, 500.0), (500.0, 900.0),
                                                            (900.0, 1000.0)]
    assert [iv["r_out"] for iv in above] == [0.25, 0.15, 0.15]
    assert [iv["r_o"] for iv in above] == [0.06, 0.06, 0.1]
    assert [iv["r_i"] for iv in above] == [0.05, 0.05, 0.05]
    assert [(iv["top"], iv["bottom"], iv["r_out"]) for iv in below] == [(1000.0, 1200.0, 0.125)]
    segs = se.annulus_segments(WALL, STRING, BIT)
    assert [L for _, L in segs] == [500.0, 400.0, 100.0]
    assert segs[0][0] == pytest.approx(math.pi * (0.25**2 - 0.06**2), rel=1e-15)
    assert segs[2][0] == pytest.approx(math.pi * (0.15**2 - 0.1**2), rel=1e-15)
    assert se.annulus_segments(WALL, STRING, BIT, below_bit=True)[-1] == pytest.approx(
        (math.pi * 0.125**2, 200.0))
    # bit shallower than the casing shoe: boundaries 400 (BHA top), 500 (riser bottom)
    above, below = se.intervals(WALL, STRING, 500.0)
    assert [(iv["top"], iv["bottom"]) for iv in above] == [(0.0, 400.0), (400.0, 500.0)]
    assert [(iv["top"], iv["bottom"]) for iv in below] == [(500.0, 1000.0), (1000.0, 1200.0)]
    with pytest.raises(ValueError):
        se.intervals(WALL, STRING, 1300.0)                           # below TD
    with pytest.raises(ValueError):
        se.intervals([(1000.0, 0.15)], STRING, BIT)                  # BHA does not fit


def test_statics_hand_numbers():
    g, rho = 9.81, 1200.0
    # weight in air: (180*100 + 30*900) g = 45000 g
    # tube volume: 100 (pi/4)(0.2^2 - 0.1^2) + 900 (pi/4)(0.12^2 - 0.1^2)
    #            = 100 * 0.0075 pi + 900 * 0.0011 pi = 1.74 pi m^3
    hook = 45000.0 * 9.81 - 1200.0 * 9.81 * 1.74 * math.pi
    assert se.hook_load_buoyed(STRING, BIT, rho) == pytest.approx(hook, rel=1e-13)
    d = se.hook_load_buoyed(STRING, BIT, rho, details=True)
    assert d["W_air"] == pytest.approx(441450.0, rel=1e-14)
    assert d["V_tube"] == pytest.approx(1.74 * math.pi, rel=1e-14)
    assert d["hook_bf"] == pytest.approx(441450.0 * (1.0 - 1200.0 / 7800.0), rel=1e-14)
    # buoyancy-factor form equals the tube form when mass = rho_p * tube area
    s2 = [{"length": 100.0, "od": 0.2, "id": 0.1, "mass": 7800.0 * 0.0075 * math.pi},
          {"length": None, "od": 0.12, "id": 0.1, "mass": 7800.0 * 0.0011 * math.pi}]
    d2 = se.hook_load_buoyed(s2, BIT, rho, details=True)
    assert d2["hook"] == pytest.approx(d2["hook_bf"], rel=1e-13)
    # annulus 0..500: (pi/4)(0.25 - 0.0144) 500 = (pi/4) 117.8
    #         500..900: (pi/4)(0.09 - 0.0144) 400 = (pi/4) 30.24
    #         900..1000: (pi/4)(0.09 - 0.04) 100 = (pi/4) 5.0      -> (pi/4) 153.04
    assert se.annulus_volume(WALL, STRING, BIT) == pytest.approx(0.25 * math.pi * 153.04, rel=1e-13)
    assert se.bore_volume(STRING, BIT) == pytest.approx(0.25 * math.pi * 0.01 * 1000.0, rel=1e-13)
    assert se.below_bit_volume(WALL, BIT) == pytest.approx(0.25 * math.pi * 0.0625 * 200.0,
                                                          rel=1e-13)
    assert se.below_bit_volume(WALL, 1200.0) == 0.0
    assert se.static_bottom_hole_pressure(1200.0, rho) == pytest.approx(1e5 + 1200 * 9.81 * 1200,
                                                                        rel=1e-15)
    assert se.static_bottom_hole_pressure(1200.0, rho, g=10.0, p_top=0.0) == 1.44e7


# ----------------------------------------------------------------------------- steady swab
def test_swab_single_interval_is_one_call():
    wall = [(2000.0, 0.2159)]
    string = [{"length": None, "od": 0.127, "id": 0.1086, "mass": 29.0}]
    ro, rw = 0.0635, 0.10795
    for v in (0.7, -0.4):
        ref = ea.concentric_moving_wall(-math.pi * ro**2 * v, v, ro, rw, *HB, n_profile=3)
        dp = se.steady_swab(wall, string, 1500.0, v, *HB)
        assert dp == pytest.approx(ref["dpdx"] * 1500.0, rel=1e-13)


def test_swab_two_sections_and_casing_sum():
    rw, rc, rp, rb = 0.10795, 0.1106, 0.0635, 0.08255
    wall = [(800.0, 2 * rc), (3000.0, 2 * rw)]
    string = [{"length": 120.0, "od": 2 * rb, "id": 0.0714, "mass": 150.0},
              {"length": None, "od": 2 * rp, "id": 0.1086, "mass": 29.0}]
    v = 0.8
    dp, rows = se.steady_swab(wall, string, 2500.0, v, *HB, details=True)
    parts = [(800.0, rp, rc), (2380.0 - 800.0, rp, rw), (120.0, rb, rw)]
    ref = sum(ea.concentric_moving_wall(-math.pi * r**2 * v, v, r, R, *HB, n_profile=3)["dpdx"] * L
              for L, r, R in parts)
    assert dp == pytest.approx(ref, rel=1e-13)
    assert [r["length"] for r in rows] == pytest.approx([L for L, _, _ in parts])
    assert [r["Q"] for r in rows] == pytest.approx([-math.pi * r**2 * v for _, r, _ in parts])
    assert sum(r["dp"] for r in rows) == pytest.approx(dp, rel=1e-14)
    # same thing through the older two-section helper with its "casing" option
    old = ea.steady_swab_concentric(2380.0, 120.0, rw, rp, rb, v, *HB, casing=(800.0, rc))
    assert dp == pytest.approx(old, rel=1e-12)


def _newtonian_moving_wall_Q(G, v_p, ri, ro, mu):
    """Closed-form Newtonian annulus flow with a moving inner wall (up-positive, G = dp/dz).

    (1/r) d(r mu du/dr)/dr = G  ->  u(r) = G r^2 / (4 mu) + B ln r + const.  With u(ro) = 0:
        u(r) = (G / (4 mu)) (r^2 - ro^2) + B ln(r / ro),
    and u(ri) = v_p:  B = [v_p - (G / (4 mu)) (ri^2 - ro^2)] / ln(ri / ro).
    Q = 2 pi int_ri^ro r u dr with
        int r (r^2 - ro^2) dr = -(ro^2 - ri^2)^2 / 4,
        int r ln(r / ro) dr   = -(ro^2 - ri^2) / 4 - (ri^2 / 2) ln(ri / ro):
    Q = 2 pi [ -(G / (16 mu)) (ro^2 - ri^2)^2 - B ((ro^2 - ri^2) / 4 + (ri^2 / 2) ln(ri / ro)) ].
    """
    lnr = math.log(ri / ro)
    B = (v_p - G / (4.0 * mu) * (ri**2 - ro**2)) / lnr
    return 2.0 * math.pi * (-G / (16.0 * mu) * (ro**2 - ri**2) ** 2
                            - B * ((ro**2 - ri**2) / 4.0 + 0.5 * ri**2 * lnr))


def _newtonian_dpdx(v_p, ri, ro, mu):
    """Closed-end swab gradient: solve Q(G, v_p) = -pi ri^2 v_p (Q is affine in G)."""
    a = _newtonian_moving_wall_Q(1.0, 0.0, ri, ro, mu)
    b = _newtonian_moving_wall_Q(0.0, v_p, ri, ro, mu)
    G = (-math.pi * ri**2 * v_p - b) / a
    return -G


def test_newtonian_closed_form_formula_itself():
    # the closed form agrees with the module's Poiseuille + Couette split
    ri, ro, G, v = 0.065, 0.108, 700.0, 0.9
    assert _newtonian_moving_wall_Q(G, v, ri, ro, MU) == pytest.approx(
        ea.newtonian_concentric_Q(-G, ri, ro, MU) + ea.newtonian_couette_Q(v, ri, ro), rel=1e-12)


def test_swab_newtonian_closed_form_and_antisymmetry():
    rw, rc, rp, rb = 0.10795, 0.1106, 0.0635, 0.08255
    wall = [(800.0, 2 * rc), (3000.0, 2 * rw)]
    string = [{"length": 120.0, "od": 2 * rb, "id": 0.0714, "mass": 150.0},
              {"length": None, "od": 2 * rp, "id": 0.1086, "mass": 29.0}]
    newt = (0.0, MU, 1.0)
    v = 0.6
    parts = [(800.0, rp, rc), (1580.0, rp, rw), (120.0, rb, rw)]
    ref = sum(_newtonian_dpdx(v, r, R, MU) * L for L, r, R in parts)
    out = se.steady_swab(wall, string, 2500.0, v, *newt)
    inn = se.steady_swab(wall, string, 2500.0, -v, *newt)
    assert out == pytest.approx(ref, rel=1e-9)
    assert out < 0.0 < inn                                   # trip out swab, trip in surge
    assert abs(inn + out) <= 1e-6 * abs(out)                 # antisymmetric
    assert se.steady_swab(wall, string, 2500.0, 2 * v, *newt) == pytest.approx(2 * out, rel=1e-9)
    # HB: still a negative swab / positive surge, antisymmetric (odd constitutive law)
    hb_out = se.steady_swab(wall, string, 2500.0, v, *HB)
    hb_in = se.steady_swab(wall, string, 2500.0, -v, *HB)
    assert hb_out < 0.0 < hb_in
    assert abs(hb_in + hb_out) <= 1e-9 * abs(hb_out)
    assert se.steady_swab(wall, string, 2500.0, 0.0, *HB) == 0.0


def test_string_input_validation():
    with pytest.raises(ValueError):
        se.string_sections([{"length": None, "od": 0.1, "id": 0.05, "mass": 1.0},
                            {"length": None, "od": 0.1, "id": 0.05, "mass": 1.0}], 100.0)
    with pytest.raises(ValueError):
        se.string_sections([{"length": 150.0, "od": 0.1, "id": 0.05, "mass": 1.0},
                            {"length": None, "od": 0.1, "id": 0.05, "mass": 1.0}], 100.0)
    ss = se.string_sections(STRING, BIT)
    assert [(s["top"], s["bottom"]) for s in ss] == [(900.0, 1000.0), (0.0, 900.0)]
