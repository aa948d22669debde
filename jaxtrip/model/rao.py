"""The rig's heave RAO |z_rig / zeta| (thesis Section 6.3, eq. 6.11): the table
(:class:`RaoTable`), read from CSV (:func:`load_rao`, the shipped MSS semi-submersible by
default, read once) or unity (:func:`unit_rao`), and its interpolation
(:func:`rao_amplitude`, linear in wave period). Pure JAX where it is traced."""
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

from .pytree import pytree_dataclass, static_field
from .spectrum import _safe_pos

__all__ = ["RaoTable", "load_rao", "unit_rao", "rao_amplitude", "DEFAULT_RAO_FILE"]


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
