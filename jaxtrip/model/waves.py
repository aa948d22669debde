"""Sea state and rig heave (thesis Section 6.3, eqs. 6.10-6.12).

Pipeline: wave spectrum S(omega) (Torsethaugen, NORSOK N-003) -> rig response spectrum
R = S * RAO^2 (6.11) -> component amplitudes sqrt(2 R d_omega) (6.10) -> heave as a sum of
sinusoids with random phases (6.12). Everything is pure JAX (``jit``/``vmap``/``grad``).

Heave is up-positive [m]. Angular frequencies are in rad/s, spectra in m^2*s/rad.

Public API
----------
``torsethaugen(omega, Hs, Tp, exact_norm=True)``      wave spectrum S(omega)
``load_rao(path=None) -> RaoTable``; ``unit_rao()``    heave RAO tables
``rao_amplitude(omega, table)``                        |RAO| interpolated (linear in period)
``frequency_grid(sea, dtype)``                         bin-centre grid (omega_k, d_omega)
``realise(key, Hs, Tp, sea, rao=None, dtype)``         random ``WaveField`` (6.12)
``sinusoid(amplitude, period, dtype)``                 one-component ``WaveField``
``heave(field, t) -> (z, v, a)``                       analytic rig heave
``heave_variance(field)``                              sum A_k^2 / 2
``heave_phasors(field, t0, dt)``, ``advance(state)``,
``phasor_values(state)``, ``reanchor(state, field)``   cheap time stepping
"""
from __future__ import annotations

import csv
import functools
import math
import os
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from .params import SeaStateParams
from .pytree import pytree_dataclass, static_field

__all__ = [
    "torsethaugen", "RaoTable", "load_rao", "unit_rao", "rao_amplitude", "DEFAULT_RAO_FILE",
    "WaveField", "frequency_grid", "realise", "sinusoid", "heave", "heave_variance",
    "PhasorState", "heave_phasors", "advance", "phasor_values", "reanchor",
]

G = 9.81  # m/s^2, as in params.WellParams.g

# ---------------------------------------------------------------------------------------
# Torsethaugen spectrum
# ---------------------------------------------------------------------------------------

# Empirical constants of the simplified Torsethaugen-Haver (2004) model, Table 1 of the paper;
# the same values are in NORSOK N-003 Annex A and DNV-RP-C205 Sec. 3.5.6.
_AF, _AE, _AU = 6.6, 2.0, 25.0          # T_f = a_f Hs^(1/3), T_l = a_e Hs^(1/2), T_u = 25 s
_A10, _A1, _KG, _B1 = 0.7, 0.5, 35.0, 2.0
_A20, _A2, _A3 = 0.6, 0.3, 6.0
_R = 0.857                              # exponent of the steepness in gamma
_G0 = 3.26                              # 1 / int x^-4 exp(-x^-4) dx (exact: 4/Gamma(3/4) = 3.2637)
_SIGMA_A, _SIGMA_B = 0.07, 0.09         # JONSWAP widths below / above the peak

# Gauss-Legendre nodes for the exact normalisation (see ``torsethaugen``): the peak
# enhancement gamma^b(x) - 1 is negligible (< 1e-15 relative) outside x = f*Tp in [0.4, 1.8].
_BASE_INTEGRAL = math.gamma(0.75) / 4.0   # int_0^inf x^-4 exp(-x^-4) dx


def _gl_nodes(lo: float, hi: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(n)
    return 0.5 * (hi - lo) * x + 0.5 * (hi + lo), 0.5 * (hi - lo) * w


_XA, _WA = _gl_nodes(0.4, 1.0, 48)
_XB, _WB = _gl_nodes(1.0, 1.8, 48)


def _safe_pos(x):
    """(x where x > 0 else 1, mask): keeps powers, logs and sqrt out of NaN gradients."""
    m = x > 0
    return jnp.where(m, x, jnp.ones_like(x)), m


def _enh_exponent(x):
    """JONSWAP peak-enhancement exponent b(x) = exp(-(x - 1)^2 / (2 sigma^2)), x = f*Tp."""
    sigma = jnp.where(x < 1.0, _SIGMA_A, _SIGMA_B)
    return jnp.exp(-((x - 1.0) ** 2) / (2.0 * sigma ** 2))


def _shape_fn(x, gamma):
    """Unnormalised shape x^-4 exp(-x^-4) gamma^b(x), x = f*Tp > 0."""
    x4 = x ** -4
    return x4 * jnp.exp(-x4) * jnp.exp(_enh_exponent(x) * jnp.log(gamma))


def _shape_integral(gamma):
    """int_0^inf x^-4 exp(-x^-4) gamma^b(x) dx, by quadrature of the enhancement only."""
    g = jnp.asarray(gamma)[..., None]
    dtype = jnp.result_type(g.dtype, jnp.float32)
    out = jnp.asarray(_BASE_INTEGRAL, dtype)
    for xq, wq in ((_XA, _WA), (_XB, _WB)):
        xq = jnp.asarray(xq, dtype)
        wq = jnp.asarray(wq, dtype)
        enh = jnp.expm1(_enh_exponent(xq) * jnp.log(g))        # gamma^b - 1
        out = out + jnp.sum(wq * xq ** -4 * jnp.exp(-xq ** -4) * enh, axis=-1)
    return out


def _peak(omega, H, Tp, gamma, exact_norm):
    """One JONSWAP-like peak (generalised gamma N = M = 4) in rad/s; zero where H == 0."""
    Tp_s, _ = _safe_pos(Tp)
    x = omega * Tp_s / (2.0 * jnp.pi)                           # f * Tp
    if exact_norm:
        norm = 1.0 / _shape_integral(gamma)
    else:
        # NORSOK / DNV A_gamma; gamma >= 1 here, so log(gamma)^1.19 is real.
        norm = _G0 * (1.0 + 1.1 * jnp.log(gamma) ** 1.19) / gamma
    # S(f) = H^2 Tp / 16 * norm * shape(f Tp);  S(omega) = S(f) / (2 pi)
    return H ** 2 * Tp_s / (16.0 * 2.0 * jnp.pi) * norm * _shape_fn(x, gamma)


def _split_sqrt(q):
    q_s, m = _safe_pos(q)
    return jnp.where(m, jnp.sqrt(q_s), 0.0)


@functools.partial(jax.jit, static_argnames="exact_norm")
def torsethaugen(omega, Hs, Tp, exact_norm: bool = True):
    """Torsethaugen double-peak wave spectrum S(omega) [m^2*s/rad], omega in rad/s.

    The simplified model of Torsethaugen & Haver (2004), "Simplified double peak spectral
    model for ocean waves", ISOPE 2004 paper 2004-JSC-193, as standardised in NORSOK N-003
    (Annex A) and DNV-RP-C205 (Sec. 3.5.6); cross-checked against the parameter table used
    by the open-source ``waveresponse`` package (4Subsea). The thesis (Section 6.3, Fig. 6.5,
    ref. [25]) uses this spectrum for eqs. 6.10-6.11.

    With T_f = 6.6 Hs^(1/3) (fully developed sea), T_l = 2 Hs^(1/2), T_u = 25 s,
    S = sum_j S_j, S_j(f) = H_j^2 T_pj / 16 * G0 A_gamma x^-4 exp(-x^-4) gamma_j^b(x),
    x = f T_pj, b = exp(-(x-1)^2 / (2 sigma^2)), sigma = 0.07 (x < 1) / 0.09, G0 = 3.26,
    A_gamma = (1 + 1.1 ln(gamma)^1.19) / gamma, and S(omega) = S(f) / (2 pi):

    * wind dominated (Tp <= T_f): eps_l = (T_f - Tp)/(T_f - T_l), r_w = 0.7 + 0.3 exp(-(2 eps_l)^2);
      primary H_1 = r_w Hs, T_p1 = Tp, gamma = 35 (2 pi H_1 / (g Tp^2))^0.857;
      secondary (swell) H_2 = sqrt(1 - r_w^2) Hs, T_p2 = T_f + 2 s, gamma = 1.
    * swell dominated (Tp > T_f): eps_u = (Tp - T_f)/(T_u - T_f), r_s = 0.6 + 0.4 exp(-(eps_u/0.3)^2);
      primary H_1 = r_s Hs, T_p1 = Tp, gamma = 35 (2 pi Hs / (g T_f^2))^0.857 (1 + 6 eps_u);
      secondary (wind sea) H_2 = sqrt(1 - r_s^2) Hs, T_p2 = 6.6 H_2^(1/3), gamma = 1.

    Choices made here (not in the standard):

    * eps_l and eps_u are clipped to [0, 1] (the model's stated range T_l <= Tp <= T_u), and
      gamma to >= 1: for Hs below about 4 m the wind-sea formula gives gamma < 1 near
      Tp = T_f, where ln(gamma)^1.19 is undefined.
    * ``exact_norm=True`` (default) replaces G0 * A_gamma by the exact 1 / int x^-4
      exp(-x^-4) gamma^b dx (Gauss-Legendre quadrature of the peak enhancement, analytic
      base Gamma(3/4)/4), so int_0^inf S d_omega = Hs^2/16 (measured within 1e-4 on
      Hs in [0.5, 15] m, Tp in [3, 25] s). The standard's approximate A_gamma is off by
      -1.9 % to +3.4 % of Hs^2/16 there (+1.9 % at Hs = 6 m, Tp = 12 s), more than the 1 %
      wanted. ``exact_norm=False`` gives the standard as written.

    ``omega``, ``Hs`` and ``Tp`` broadcast elementwise. ``Hs = 0`` gives exact zeros with
    zero (not NaN) gradients; omega <= 0 gives 0. Differentiable in Hs and Tp (the two
    regimes meet continuously at Tp = T_f; the derivative has a kink there).
    """
    omega = jnp.asarray(omega)
    dtype = jnp.result_type(omega.dtype, jnp.asarray(Hs).dtype, jnp.asarray(Tp).dtype, jnp.float32)
    omega = omega.astype(dtype)
    Hs = jnp.asarray(Hs, dtype)
    Tp = jnp.asarray(Tp, dtype)
    Hs_s, hs_pos = _safe_pos(Hs)
    om_s, om_pos = _safe_pos(omega)

    Tf = _AF * Hs_s ** (1.0 / 3.0)
    Tl = _AE * jnp.sqrt(Hs_s)
    two_pi_g = 2.0 * jnp.pi / G

    # Wind-sea dominated branch.
    eps_l = jnp.clip((Tf - Tp) / (Tf - Tl), 0.0, 1.0)
    e_w = (eps_l / _A1) ** 2
    r_w = _A10 + (1.0 - _A10) * jnp.exp(-e_w)
    q_w = (1.0 - _A10) * (-jnp.expm1(-e_w)) * (1.0 + r_w)        # 1 - r_w^2
    H1_w = r_w * Hs_s
    H2_w = Hs_s * _split_sqrt(q_w)
    g1_w = jnp.maximum(_KG * (two_pi_g * H1_w / Tp ** 2) ** _R, 1.0)
    S_w = (_peak(om_s, H1_w, Tp, g1_w, exact_norm)
           + _peak(om_s, H2_w, Tf + _B1, jnp.ones_like(g1_w), exact_norm))

    # Swell dominated branch.
    eps_u = jnp.clip((Tp - Tf) / jnp.maximum(_AU - Tf, 1e-3), 0.0, 1.0)
    e_s = (eps_u / _A2) ** 2
    r_s = _A20 + (1.0 - _A20) * jnp.exp(-e_s)
    q_s = (1.0 - _A20) * (-jnp.expm1(-e_s)) * (1.0 + r_s)        # 1 - r_s^2
    H1_s = r_s * Hs_s
    H2_s = Hs_s * _split_sqrt(q_s)
    H2_s_safe, _ = _safe_pos(H2_s)
    g1_s = jnp.maximum(_KG * (two_pi_g * Hs_s / Tf ** 2) ** _R * (1.0 + _A3 * eps_u), 1.0)
    S_s = (_peak(om_s, H1_s, Tp, g1_s, exact_norm)
           + _peak(om_s, H2_s, _AF * H2_s_safe ** (1.0 / 3.0), jnp.ones_like(g1_s), exact_norm))

    S = jnp.where(Tp <= Tf, S_w, S_s)
    return jnp.where(hs_pos & om_pos, S, jnp.zeros_like(S))


# ---------------------------------------------------------------------------------------
# Heave RAO
# ---------------------------------------------------------------------------------------

DEFAULT_RAO_FILE = Path(__file__).resolve().parents[1] / "data" / "semisub_heave_rao.csv"

_X_COLUMNS = ("period_s", "omega_rad_s", "freq_hz")
_AMP_COLUMNS = ("heave_amp_m_per_m", "amplitude")


@pytree_dataclass
class RaoTable:
    """Heave RAO magnitude |z_rig / zeta| [m/m] tabulated at ascending ``omega`` [rad/s].

    ``omega`` and ``amplitude`` are pytree leaves (numpy arrays from ``load_rao``);
    ``source`` (static) says where the table came from.
    """

    omega: Any
    amplitude: Any
    source: str = static_field("")


def _rao_error(path, msg):
    return ValueError(f"RAO file {str(path)!r}: {msg}")


def _parse_rao_csv(path: Path) -> RaoTable:
    if not path.is_file():
        raise _rao_error(path, "file does not exist")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise _rao_error(path, f"cannot be read ({exc})") from None
    comments, rows = [], []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.strip()
        if not s:
            continue
        if s.startswith("#"):
            comments.append(s.lstrip("#").strip())
            continue
        rows.append((lineno, s))
    if not rows:
        raise _rao_error(path, "no header line and no data (only comments or empty)")
    (hline, header), data = rows[0], rows[1:]
    names = [c.strip().lower() for c in next(csv.reader([header]))]
    xcol = next((c for c in _X_COLUMNS if c in names), None)
    acol = next((c for c in _AMP_COLUMNS if c in names), None)
    if xcol is None or acol is None:
        missing = [] if xcol else [f"one of {list(_X_COLUMNS)}"]
        missing += [] if acol else [f"one of {list(_AMP_COLUMNS)}"]
        raise _rao_error(path, f"header (line {hline}) {names} lacks a column " + " and ".join(missing))
    ix, ia = names.index(xcol), names.index(acol)
    xs, amps = [], []
    for lineno, line in data:
        fields = next(csv.reader([line]))
        if len(fields) != len(names):
            raise _rao_error(path, f"line {lineno} has {len(fields)} fields, header has {len(names)}")
        try:
            x, a = float(fields[ix]), float(fields[ia])
        except ValueError:
            raise _rao_error(path, f"line {lineno}: non-numeric value in {line!r}") from None
        if not (math.isfinite(x) and math.isfinite(a)):
            raise _rao_error(path, f"line {lineno}: non-finite value in {line!r}")
        if x <= 0.0:
            raise _rao_error(path, f"line {lineno}: {xcol} must be > 0, got {x}")
        if a < 0.0:
            raise _rao_error(path, f"line {lineno}: {acol} must be >= 0, got {a}")
        xs.append(x)
        amps.append(a)
    if len(xs) < 2:
        raise _rao_error(path, f"needs at least 2 data rows, found {len(xs)}")
    x = np.asarray(xs, np.float64)
    omega = {"period_s": 2.0 * np.pi / x, "omega_rad_s": x, "freq_hz": 2.0 * np.pi * x}[xcol]
    order = np.argsort(omega)
    omega, amp = omega[order], np.asarray(amps, np.float64)[order]
    if np.any(np.diff(omega) <= 0.0):
        raise _rao_error(path, f"duplicate {xcol} values")
    omega.setflags(write=False)
    amp.setflags(write=False)
    source = f"{path.name}" + (": " + " ".join(comments) if comments else "")
    return RaoTable(omega=omega, amplitude=amp, source=source)


@functools.lru_cache(maxsize=1)
def _default_rao() -> RaoTable:
    return _parse_rao_csv(DEFAULT_RAO_FILE)


def load_rao(path: str | os.PathLike | None = None) -> RaoTable:
    """Load a heave RAO table from CSV (``None`` or ``""``: the shipped default).

    Default: ``jaxtrip/data/semisub_heave_rao.csv``, the potential-flow (WAMIT) heave RAO of
    the semi-submersible in the Marine Systems Simulator (MSS, T. I. Fossen et al.,
    github.com/cybergalactic/MSS, file HYDRO/vessels_wamit/semisub/semisub.4, head seas,
    MIT licence). It peaks at about 0.51 near 15 s, as the thesis describes for its rig
    (Section 6.3), but its heave resonance (20-30 s) is not resolved (no viscous damping).

    File format: lines starting with '#' are comments (kept in ``RaoTable.source``); the first
    other line is a comma-separated header with one abscissa column, ``period_s`` [s],
    ``omega_rad_s`` [rad/s] or ``freq_hz`` [Hz] (first found in that order), and one
    amplitude column, ``heave_amp_m_per_m`` or ``amplitude`` [m/m]; other columns are
    ignored. Rows may be in any order. Abscissae must be > 0 and distinct, amplitudes >= 0.

    Raises ``ValueError`` naming the file and the problem for a missing, unreadable or
    malformed file.
    """
    if path is None or str(path) == "":
        return _default_rao()
    return _parse_rao_csv(Path(path))


def unit_rao() -> RaoTable:
    """RAO = 1 at all frequencies: the rig follows the wave elevation itself."""
    return RaoTable(omega=np.array([1e-3, 1e3]), amplitude=np.array([1.0, 1.0]),
                    source="unity RAO (wave surface elevation)")


@jax.jit
def rao_amplitude(omega, table: RaoTable):
    """|RAO|(omega) [m/m]: piecewise-linear in wave PERIOD between table points, held
    constant beyond the table ends.

    Why period: the shipped table is sampled in period (4.5-15 s every 0.5-1 s, then only
    20, 30, 40, 50, 100 s), and linear interpolation in the tabulated variable assumes
    nothing between its points. Between 15 and 30 s (RAO 0.51 at 15 s, 0.18 at 20 s, 1.06 at
    30 s) the potential-flow table cannot resolve the heave cancellation/resonance; the
    straight lines are a deliberate "no invented resonance" choice. With the default sea
    (Hs = 6 m, Tp = 12 s) that band carries almost no wave energy: periods above 20 s hold
    0.02 % of the wave variance and 0.01 % of the heave variance on the default grid.
    (Linear in frequency instead would change that heave variance by 0.4 %.)
    A user table with a resolved (damped) resonance is used as given.

    Ends: below the shortest tabulated period the first value is held (0.013 at 4.5 s for the
    default: heave there is negligible, as it should be); beyond the longest, the last
    value (1.0002 at 100 s: the rig follows long waves, RAO -> 1). The default grid
    [0.2, 2.5] rad/s spans periods 2.5-31.4 s. User tables should extend to long periods,
    since the end value is held. omega <= 0 is treated as an infinite period.
    """
    omega = jnp.asarray(omega)
    dtype = jnp.result_type(omega.dtype, jnp.float32)
    om_s, pos = _safe_pos(omega.astype(dtype))
    period = 2.0 * jnp.pi / om_s
    tab_period = 2.0 * jnp.pi / jnp.asarray(table.omega, dtype)[::-1]      # ascending
    tab_amp = jnp.asarray(table.amplitude, dtype)[::-1]
    amp = jnp.interp(period, tab_period, tab_amp)
    return jnp.where(pos, amp, tab_amp[-1])


# ---------------------------------------------------------------------------------------
# Realisation (6.12)
# ---------------------------------------------------------------------------------------

@pytree_dataclass
class WaveField:
    """Rig heave as a sum of sinusoids: z(t) = sum_k amplitude_k sin(omega_k t + phase_k).

    Arrays of shape (..., K): ``omega`` [rad/s], ``amplitude`` [m] (rig heave per component,
    i.e. wave amplitude times RAO), ``phase`` [rad].
    """

    omega: Any
    amplitude: Any
    phase: Any


def frequency_grid(sea: SeaStateParams, dtype=jnp.float32):
    """Equidistant bin-centre grid: (omega_k = omega_min + (k + 1/2) d_omega, d_omega),
    d_omega = (omega_max - omega_min) / n_freq.

    The wave-group envelope of a realisation repeats after 2 pi / d_omega (the carrier is then
    shifted by one common phase): 546 s for the defaults (200 components on [0.2, 2.5]
    rad/s). Runs (pre-roll included) must be shorter; raise ``n_freq`` for longer ones.
    """
    n = int(sea.n_freq)
    lo, hi = float(sea.omega_min), float(sea.omega_max)
    if not (n > 0 and 0.0 < lo < hi):
        raise ValueError(f"bad frequency grid: n_freq={n}, omega_min={lo}, omega_max={hi}")
    d = (hi - lo) / n
    omega = lo + (np.arange(n, dtype=np.float64) + 0.5) * d
    return jnp.asarray(omega, dtype), jnp.asarray(d, dtype)


def _resolve_rao(rao, sea: SeaStateParams) -> RaoTable:
    if rao is None:
        return load_rao(sea.rao_file or None)
    if isinstance(rao, str):
        if rao == "unity":
            return unit_rao()
        return load_rao(rao)
    return rao


def _sqrt0(x):
    """sqrt with zero value and zero gradient at x <= 0."""
    x_s, m = _safe_pos(x)
    return jnp.where(m, jnp.sqrt(x_s), jnp.zeros_like(x))


def realise(key, Hs, Tp, sea: SeaStateParams = SeaStateParams(), rao=None,
            dtype=jnp.float32) -> WaveField:
    """One random realisation of rig heave (eqs. 6.10-6.12).

    amplitude_k = RAO(omega_k) sqrt(2 S(omega_k) d_omega) = sqrt(2 R(omega_k) d_omega),
    R = S RAO^2 (6.11), S = ``torsethaugen(omega, Hs, Tp)``; phase_k uniform on [0, 2 pi)
    from ``key`` (drawn in float32 and cast, so a seed gives the same sea in float32 and float64); omega_k from ``frequency_grid(sea)`` (bin centres, no jitter).

    ``Hs``, ``Tp`` are the sea state (``sea.Hs``/``sea.Tp`` are not read, so they can be
    batched separately); ``sea`` supplies the grid (n_freq, omega_min, omega_max) and, when
    ``rao`` is None, ``sea.rao_file`` ("" = the shipped MSS semi-sub table, see ``load_rao``).
    ``rao``: a ``RaoTable``, None, a CSV path, or "unity" (RAO = 1: wave elevation itself).
    Strings are resolved in Python, so under ``jit`` pass them by closure, not as arguments.

    Vectorises with ``jax.vmap(realise, in_axes=(0, 0, 0, None, None))``; differentiable in Hs
    and Tp. ``Hs = 0`` gives all-zero amplitudes (no motion). ``dtype=jnp.float64`` needs
    ``jax.enable_x64``. Note the grid misses the spectral tail above omega_max: about 1 % of
    Hs^2/16 at Tp = 12 s, more for short Tp (the thesis grid did the same).
    """
    table = _resolve_rao(rao, sea)
    # the table in the run's precision (a jitted callee must not see a mix of precisions)
    table = RaoTable(omega=jnp.asarray(table.omega, dtype), amplitude=jnp.asarray(table.amplitude, dtype),
                     source=table.source)
    omega, d_omega = frequency_grid(sea, dtype)
    return _realise(key, jnp.asarray(Hs, dtype), jnp.asarray(Tp, dtype), omega, d_omega, table)


@jax.jit
def _realise(key, Hs, Tp, omega, d_omega, table):
    dtype = omega.dtype
    S = torsethaugen(omega, Hs, Tp)
    amp = rao_amplitude(omega, table).astype(dtype) * _sqrt0(2.0 * S * d_omega)
    # drawn in float32 whatever the run's precision, so one seed is one sea in both precisions
    phase = jax.random.uniform(key, omega.shape, jnp.float32, 0.0, 2.0 * jnp.pi).astype(dtype)
    return WaveField(omega=omega, amplitude=amp.astype(dtype), phase=phase)


def sinusoid(amplitude=5.0, period=10.0, dtype=jnp.float32) -> WaveField:
    """Deterministic heave z = A sin(2 pi t / T) (one component): the thesis's 5 m / 10 s
    validation heave (``SimParams.heave_amp``, ``heave_period``). Differentiable in A, T."""
    A = jnp.asarray(amplitude, dtype)
    T = jnp.asarray(period, dtype)
    return WaveField(omega=(2.0 * jnp.pi / T)[..., None], amplitude=A[..., None],
                     phase=jnp.zeros_like(A)[..., None])


@jax.jit
def heave(field: WaveField, t):
    """Rig heave position z [m, up], velocity v [m/s] and acceleration a [m/s^2] at time t.

    z = sum A sin(w t + p), v = sum A w cos(w t + p), a = -sum A w^2 sin(w t + p).
    Broadcasting: ``t[..., None]`` against the field arrays (..., K), summed over K, so a
    scalar t gives the field's batch shape and an array t of shape (T,) with a single field
    gives (T,). In float32 the phase w t is rounded to ~1e-7 relative (about 1e-5 rad at
    t = 60 s), which bounds the accuracy of long runs.
    """
    t = jnp.asarray(t, jnp.result_type(field.omega))[..., None]
    arg = field.omega * t + field.phase
    s, c = jnp.sin(arg), jnp.cos(arg)
    Aw = field.amplitude * field.omega
    z = jnp.sum(field.amplitude * s, axis=-1)
    v = jnp.sum(Aw * c, axis=-1)
    a = -jnp.sum(Aw * field.omega * s, axis=-1)
    return z, v, a


def heave_variance(field: WaveField):
    """Ensemble (and long-time) variance of z: sum_k A_k^2 / 2 [m^2]."""
    return 0.5 * jnp.sum(field.amplitude ** 2, axis=-1)


# ---------------------------------------------------------------------------------------
# Phasor stepping
# ---------------------------------------------------------------------------------------

@pytree_dataclass
class PhasorState:
    """Per-component complex phasors c_k = A_k exp(i (w_k t + p_k)) at t = t0 + n dt.

    ``rot_m1`` = exp(i w dt) - 1 (kept as the small difference from 1, so the rotation is
    represented to full relative precision); ``omega`` weights v and a; ``n`` counts steps.
    """

    c: Any
    rot_m1: Any
    omega: Any
    t0: Any
    dt: Any
    n: Any


def _phasor(field: WaveField, t):
    arg = field.omega * jnp.asarray(t, field.omega.dtype)[..., None] + field.phase
    return jax.lax.complex(field.amplitude * jnp.cos(arg), field.amplitude * jnp.sin(arg))


def heave_phasors(field: WaveField, t0, dt) -> PhasorState:
    """Phasor state at t0 for stepping by dt with K complex multiply-adds per step (no sin/cos).

    A batched field (..., K) gives a batched state (t0, dt, n broadcast to the batch shape),
    usable directly or under ``vmap``.

    The rotation is applied as c <- c + c (exp(i w dt) - 1), with exp(i w dt) - 1 =
    -2 sin^2(w dt / 2) + i sin(w dt) computed without cancellation: rounding a float32
    exp(i w dt) directly makes a systematic per-step phase/magnitude error of ~1e-7 (measured
    7e-5 of max |z| after 10^4 steps). Measured with this form (float32, default sea, Hs = 6 m,
    Tp = 12 s, dt = 5 ms), against float64 analytic heave: 4e-6 of max |z|, |v|, |a| after
    10^4 steps, 2e-5 after 2e5 steps (about the float32 accuracy of ``heave`` itself).
    For much longer runs call ``reanchor`` now and then (e.g. every 10^5 steps).
    """
    dtype = field.omega.dtype
    batch = jnp.shape(field.omega)[:-1]
    t0 = jnp.broadcast_to(jnp.asarray(t0, dtype), batch)
    dt = jnp.broadcast_to(jnp.asarray(dt, dtype), batch)
    th = field.omega * dt[..., None]
    rot_m1 = jax.lax.complex(-2.0 * jnp.sin(0.5 * th) ** 2, jnp.sin(th))
    return PhasorState(c=_phasor(field, t0), rot_m1=rot_m1, omega=field.omega, t0=t0, dt=dt,
                       n=jnp.zeros(batch, jnp.int32))


def phasor_values(state: PhasorState):
    """(z, v, a) at the state's time t0 + n dt."""
    im, re = jnp.imag(state.c), jnp.real(state.c)
    z = jnp.sum(im, axis=-1)
    v = jnp.sum(state.omega * re, axis=-1)
    a = -jnp.sum(state.omega ** 2 * im, axis=-1)
    return z, v, a


def advance(state: PhasorState):
    """Advance one step dt: returns (new_state, z, v, a), the values at the NEW time
    t0 + (n + 1) dt (consistent with the returned state). Use in ``lax.scan``."""
    c = state.c + state.c * state.rot_m1
    new = PhasorState(c=c, rot_m1=state.rot_m1, omega=state.omega, t0=state.t0, dt=state.dt,
                      n=state.n + 1)
    return (new, *phasor_values(new))


def reanchor(state: PhasorState, field: WaveField) -> PhasorState:
    """Recompute the phasors exactly (K sin/cos) at the state's time t0 + n dt, removing
    accumulated drift; the step count is kept."""
    t = state.t0 + state.n.astype(state.dt.dtype) * state.dt
    return PhasorState(c=_phasor(field, t), rot_m1=state.rot_m1, omega=state.omega,
                       t0=state.t0, dt=state.dt, n=state.n)
