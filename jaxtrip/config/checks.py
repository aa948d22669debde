"""Validation of a resolved :class:`~jaxtrip.config.runconfig.RunConfig`: the built-in field and
cross-field checks (:data:`BUILTIN_CHECKS`: annulus, BHA, casing, sample rates, input files, ...) and
the checks other modules register, run by :func:`validate`.

The checks that ask the model (CFL limit, reference feasibility, trip duration) are built in
(:mod:`.model_checks`). Other modules may add cross-field checks of their own by appending a
callable ``check(cfg: RunConfig) -> None`` that raises ``ConfigError`` to :data:`extra_checks`
(or decorating it with :func:`register_check`); :func:`validate` runs them after the built-in
checks.
"""
from __future__ import annotations

import csv
import functools
import math
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, InputFileError, format_value
from .registry import _FIELDS, check_param, get_param
from .runconfig import RunConfig, _check_run_option
from .tables import table_names
from .values import _type_name

from .model_checks import check_numerics, check_trip_duration
from .reference_input import check_reference_file

__all__ = ["validate", "extra_checks", "register_check", "CATEGORICAL", "BUILTIN_CHECKS"]


#: Cross-field checks registered by other modules: ``check(cfg: RunConfig) -> None`` raising
#: ``ConfigError``. Run by :func:`validate` after the built-in ones, in order.
extra_checks: list[Callable[[RunConfig], None]] = []


def register_check(fn: Callable[[RunConfig], None]) -> Callable[[RunConfig], None]:
    """Decorator: append ``fn`` to :data:`extra_checks` (once)."""
    if fn not in extra_checks:
        extra_checks.append(fn)
    return fn


def _all(x: Any) -> bool:
    return bool(np.all(np.asarray(x)))


def _check_fields(cfg: RunConfig) -> None:
    for key in _FIELDS:
        check_param(key, get_param(cfg.params, key))


def _check_run(cfg: RunConfig) -> None:
    _check_run_option("name", cfg.name)
    _check_run_option("kind", cfg.kind)
    _check_run_option("seed", cfg.seed)
    for opt in ("title", "description"):
        v = getattr(cfg, opt)
        if v is not None:
            _check_run_option(opt, v)
    names = table_names(cfg.specs)
    for t, v in cfg.tables.items():
        if t not in names:
            raise ConfigError(t, v, f"table [{t}] is not accepted here: the config carries no engine table "
                              "spec of that name (RunConfig.with_table adds one)")
        if not isinstance(v, Mapping):
            raise ConfigError(t, v, f"expected a table ([{t}]), got {_type_name(v)}")


def _check_annulus(cfg: RunConfig) -> None:
    w = cfg.params.well
    outer = np.asarray(w.A_d) + np.asarray(w.lambda_d) / np.asarray(w.rho_p)
    if not _all(np.asarray(w.A_w) > outer):
        raise ConfigError("well.A_w", w.A_w,
                          f"must exceed the pipe outer area A_d + lambda_d/rho_p = {np.max(outer):.4g} m^2 "
                          "(the annulus would be empty)")


def _check_bha(cfg: RunConfig) -> None:
    """The BHA lies inside the string (L_bha < L_d) and leaves an annulus around itself: its
    outer area A_d + m_bha / (rho_p L_bha) (bore plus the steel of its mass) below A_w."""
    w = cfg.params.well
    if not _all(np.asarray(w.L_bha) < np.asarray(w.L_d)):
        raise ConfigError("well.L_bha", w.L_bha, f"must be shorter than the string, well.L_d = {format_value(w.L_d)} m")
    outer = np.asarray(w.A_d) + np.asarray(w.m_bha) / (np.asarray(w.rho_p) * np.asarray(w.L_bha))
    if not _all(np.asarray(w.A_w) > outer):
        raise ConfigError("well.A_w", w.A_w,
                          f"must exceed the BHA outer area A_d + m_bha/(rho_p L_bha) = {np.max(outer):.4g} m^2 "
                          "(the annulus around the BHA would be empty; check well.m_bha and well.L_bha)")


def _swept(table: Mapping | None) -> dict[str, Any]:
    """The dotted keys of an engine table's entries (group tables flattened) -> values."""
    out: dict[str, Any] = {}
    for k, v in (table or {}).items():
        if isinstance(v, Mapping):
            out.update({f"{str(k).strip()}.{str(kk).strip()}": vv for kk, vv in v.items()})
        else:
            out[str(k).strip()] = v
    return out


def _check_casing(cfg: RunConfig) -> None:
    """With ``well.casing``: the shoe lies on the pipe, no deeper than the BHA top
    ``L_d - L_bha`` (the model's casing lines the pipe annulus only,
    :func:`jaxtrip.model.downhole.make_grid`), and the casing's inner area ``well.A_c`` exceeds
    the pipe's and the BHA's outer areas (the cased annulus is not empty; the BHA passes
    through the casing). Without it, an engine table's axis of ``well.A_c`` or
    ``well.shoe_depth`` (unless ``well.casing`` is swept too) would have no effect (given as parameters, they are
    judged by :func:`jaxtrip.config.geometry.derive`)."""
    w = cfg.params.well
    if not w.casing:
        swept: dict[str, Any] = {}
        for spec in cfg.specs:
            swept.update(_swept(cfg.table(spec.name)))
        for key in ("well.shoe_depth", "well.A_c"):
            if key in swept and "well.casing" not in swept:
                raise ConfigError(key, swept[key], "swept without a casing (well.casing = false): it has no effect; "
                                  "give well.casing_id (or set well.casing = true)")
        return
    top = np.asarray(w.L_d, float) - np.asarray(w.L_bha, float)
    if not _all(np.asarray(w.shoe_depth, float) <= top):
        raise ConfigError("well.shoe_depth", w.shoe_depth,
                          f"must not be deeper than the BHA top, well.L_d - well.L_bha = {format_value(top)} m (the "
                          "model's casing lines the pipe annulus only)")
    A_d, rho_p = np.asarray(w.A_d), np.asarray(w.rho_p)
    for outer, what, why in ((A_d + np.asarray(w.lambda_d) / rho_p, "pipe outer area A_d + lambda_d/rho_p",
                              "the cased annulus would be empty"),
                             (A_d + np.asarray(w.m_bha) / (rho_p * np.asarray(w.L_bha)),
                              "BHA outer area A_d + m_bha/(rho_p L_bha)", "the BHA must pass through the casing")):
        if not _all(np.asarray(w.A_c) > outer):
            raise ConfigError("well.A_c", w.A_c, f"must exceed the {what} = {np.max(outer):.4g} m^2 ({why})")


#: Parameters that are categorical although stored as numbers: key -> allowed values.
CATEGORICAL: dict[str, tuple[float, ...]] = {"trip.direction": (1.0, -1.0)}


def _check_categorical(cfg: RunConfig) -> None:
    """Categorical numbers (``trip.direction``) must be exactly one of their values (a range
    check would accept 0.5); elementwise for a batch."""
    for key, allowed in CATEGORICAL.items():
        v = np.asarray(get_param(cfg.params, key), dtype=float).reshape(-1)
        bad = ~np.isin(v, allowed)
        if bad.any():
            shown = get_param(cfg.params, key) if v.size == 1 else float(v[bad][0])
            raise ConfigError(key, shown, "must be exactly " + " or ".join(f"{a:+g}" for a in allowed)
                              + (" (+1 trip out, up; -1 trip in, down)" if key == "trip.direction" else ""))


def _check_sheave(cfg: RunConfig) -> None:
    h = cfg.params.hoist
    if not _all(np.asarray(h.r_sb) < np.asarray(h.r_s)):
        raise ConfigError("hoist.r_sb", h.r_sb,
                          f"sheave bearing radius must be smaller than the sheave radius hoist.r_s = {format_value(h.r_s)} m")


def _check_wave_band(cfg: RunConfig) -> None:
    w = cfg.params.waves
    if not w.omega_min < w.omega_max:
        raise ConfigError("waves.omega_max", w.omega_max,
                          f"must exceed waves.omega_min = {format_value(w.omega_min)} rad/s")


def _check_time(cfg: RunConfig) -> None:
    s = cfg.params.sim
    if not s.dt < s.duration:
        raise ConfigError("sim.dt", s.dt, f"must be smaller than sim.duration = {format_value(s.duration)} s")
    if not (math.isfinite(cfg.params.control.t_preroll) and cfg.params.control.t_preroll >= 0):
        raise ConfigError("control.t_preroll", cfg.params.control.t_preroll, "must be >= 0 s")


def _check_sample_rates(cfg: RunConfig) -> None:
    """Closed-loop runs sample the sensors and update the controller every whole number of
    plant steps: 1 / (f * dt) must be an integer >= 1."""
    if cfg.kind != "trip":
        return
    dt = cfg.params.sim.dt
    for key in ("sensors.f_mru", "sensors.f_hl", "sensors.f_enc", "control.f_c"):
        f = get_param(cfg.params, key)
        steps = 1.0 / (f * dt)
        if round(steps) < 1:
            raise ConfigError(key, f, f"faster than the plant rate 1/sim.dt = {1.0 / dt:.6g} Hz")
        if abs(steps - round(steps)) > 1e-6 * steps:
            raise ConfigError(key, f, f"sample period {1.0 / f:.6g} s is not a whole number of plant steps "
                              f"(sim.dt = {dt:.6g} s gives {steps:.4g}); pick a rate with 1/(f*dt) an integer")


def _check_preroll(cfg: RunConfig) -> None:
    """The heave filter's FFT buffer must be full when an actively compensated trip starts."""
    c, s = cfg.params.control, cfg.params.sensors
    if cfg.kind != "trip" or not np.any(np.asarray(c.active) > 0):
        return
    need = c.fft_len / s.f_mru
    if c.t_preroll < need:
        raise ConfigError("control.t_preroll", c.t_preroll,
                          f"too short to fill the heave-filter buffer: control.fft_len / sensors.f_mru = "
                          f"{c.fft_len} / {s.f_mru:g} Hz = {need:.4g} s")


def _check_rao_file(cfg: RunConfig) -> None:
    """``waves.rao_file`` exists and parses (:func:`jaxtrip.model.waves.load_rao`, the loader the
    run uses), read here at config time so that a corrupt file stops ``check``,
    ``--dry-run`` and every command before compute."""
    rao = cfg.params.waves.rao_file
    if not rao:
        return
    if Path(rao).is_dir():
        raise InputFileError("waves.rao_file", rao, "is a folder, not a CSV file")
    if not Path(rao).is_file():
        raise InputFileError("waves.rao_file", rao, "file not found (relative paths are taken from the working "
                             "directory or the config file's folder)")
    _load_rao_checked(str(rao))


def _load_rao_checked(path: str) -> None:
    """Parse the RAO file once per (path, size, mtime); ``InputFileError`` on any problem."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise InputFileError("waves.rao_file", path, f"cannot read the RAO file: {e.strerror or e}") from None
    _load_rao_cached(path, st.st_size, st.st_mtime_ns)


@functools.lru_cache(maxsize=32)
def _load_rao_cached(path: str, size: int, mtime_ns: int) -> None:
    from ..model.waves import load_rao

    try:
        load_rao(path)
    except ValueError as e:  # load_rao's own errors: "RAO file '<path>': <problem>"
        msg = str(e)
        prefix = f"RAO file {path!r}: "
        raise InputFileError("waves.rao_file", path, msg[len(prefix):] if msg.startswith(prefix) else msg) from None
    except (OSError, UnicodeError, csv.Error) as e:  # anything the loader does not wrap itself
        raise InputFileError("waves.rao_file", path, f"cannot read the RAO file: {type(e).__name__}: {e}") from None


def _check_stands(cfg: RunConfig) -> None:
    """A multi-stand trip moves the pipe through the Eulerian annulus, whose geometry stays
    that of the initial BHA position (:mod:`jaxtrip.model.downhole`): limit the total travel to the
    BHA length."""
    t, w = cfg.params.trip, cfg.params.well
    travel = int(t.n_stands) * np.asarray(t.stand_length, float)
    if np.any(travel > np.asarray(w.L_bha, float) * (1 + 1e-9)):
        raise ConfigError("trip.n_stands", t.n_stands,
                          f"{t.n_stands} stands of trip.stand_length = {format_value(t.stand_length)} m travel "
                          f"{format_value(travel)} m, more than well.L_bha = {format_value(w.L_bha)} m (the annulus "
                          "geometry follows the initial BHA position); simulate fewer stands")


def _check_mpd(cfg: RunConfig) -> None:
    """MPD (:mod:`jaxtrip.model.mpd`): an MPD mode (``mpd.on`` = 1) needs the sealed annulus
    (``mpd.rcd = true``); with the RCD, the base pump rate within the pump's rating, the
    relief valve's set pressure at most the RCD rating, the static target below the setpoint
    cap ``mpd.sp_cap`` ``mpd.p_rcd_max``, and a manifold volume the
    explicit coupling with the top annulus face can step (``mpd.V_m``). The physical ranges
    (K_c > 0, rate limits > 0, p_rcd_max > 0) are the fields' own rules."""
    m = cfg.params.mpd
    if np.any(np.asarray(m.on) > 0) and not m.rcd:
        key, value = ("mode", cfg.mode) if cfg.mode is not None else ("mpd.on", m.on)
        raise ConfigError(key, value, "MPD needs a sealed annulus (a rotating control device): set mpd.rcd = true")
    if not m.rcd:
        return
    if not _all(np.asarray(m.q_bpp0) <= np.asarray(m.q_bpp_max)):
        raise ConfigError("mpd.q_bpp0", m.q_bpp0, f"must not exceed mpd.q_bpp_max = {format_value(m.q_bpp_max)} m^3/s")
    if not _all(np.asarray(m.p_prv) <= np.asarray(m.p_rcd_max)):
        raise ConfigError("mpd.p_prv", m.p_prv, f"must not exceed the RCD rating mpd.p_rcd_max = "
                          f"{format_value(m.p_rcd_max)} Pa (a relief valve above it does not protect the RCD)")
    if not _all(np.asarray(m.p_sp) < np.asarray(m.sp_cap) * np.asarray(m.p_rcd_max)):
        raise ConfigError("mpd.p_sp", m.p_sp, f"must be below mpd.sp_cap mpd.p_rcd_max = "
                          f"{format_value(np.asarray(m.sp_cap) * np.asarray(m.p_rcd_max))} Pa "
                          "(the controller's setpoint cap)")
    if cfg.kind == "trip":
        from ..model.mpd import check_manifold
        try:
            check_manifold(m, cfg.params.well, cfg.params.sim.n_cells, cfg.params.sim.n_bha_cells,
                           float(cfg.params.sim.dt))
        except ValueError as e:
            raise ConfigError("mpd.V_m", m.V_m, str(e).split(": ", 1)[-1]) from None


#: Built-in checks, run by :func:`validate` before :data:`extra_checks`.
BUILTIN_CHECKS: list[Callable[[RunConfig], None]] = [
    _check_fields, _check_run, _check_categorical, _check_annulus, _check_bha, _check_casing, _check_sheave,
    _check_wave_band,
    _check_time, _check_sample_rates, _check_preroll, _check_rao_file, check_reference_file, _check_stands,
    _check_mpd, check_numerics,
    check_trip_duration,
]


def validate(cfg: RunConfig) -> RunConfig:
    """Run every built-in check, then :data:`extra_checks`; raise the first ``ConfigError``.

    Returns ``cfg`` so calls chain. Field checks accept batched (array) leaf values.
    """
    for check in (*BUILTIN_CHECKS, *extra_checks):
        check(cfg)
    return cfg
