"""Safe tripping speed per sea state and the weather downtime it implies: ``jaxtrip operability``.

For each hoisting mode and each simulated sea state (Hs, Tp) the simulator runs Monte Carlo
trips at a list of candidate peak tripping speeds, counts how often the bottom-hole pressure
leaves the allowed pressure window, and takes as the *safe speed* the fastest candidate whose
probability of leaving the window is below ``epsilon`` with the stated confidence (one-sided
Clopper-Pearson bound). A wave scatter diagram of the site then turns the safe-speed envelope
into the fraction of time tripping is possible at a given speed, the expected trip time, and
the expected weather downtime per trip, active heave-compensated hoisting side by side with
conventional (constant) hoisting::

    # sweeps/operability.toml (abridged): an ordinary run config (the base scenario) ...
    a_peak = 0.25
    "trip.n_stands" = 2          # stands simulated per realisation
    "trip.t_connection" = 60.0   # s in slips after each stand

    [run]
    title = "Safe tripping speed and weather downtime"
    seed = 0                     # first seed

    # ... plus an [operability] table
    [operability]
    modes = ["active", "constant"]
    Hs = [2.0, 4.0, 6.0, 8.0]                  # simulated significant wave heights [m]
    Tp = [8.0, 11.0, 14.0]                     # simulated peak periods [s]
    speeds = [0.25, 0.5, 0.75, 1.0, 1.25]      # candidate peak tripping speeds v_peak [m/s]
    seeds = 300                                # realisations per (mode, Hs, Tp, speed)
    epsilon = 0.01                             # allowed probability of leaving the window in a trip
    confidence = 0.95                          # of the one-sided Clopper-Pearson upper bound
    criterion = "upper_bound"                  # or "estimate" (k / n <= epsilon)
    dp_below_bar = 20.0                        # window: allowed drop below the static BHP [bar] ...
    dp_above_bar = 20.0                        # ... and rise above it [bar]
    # pore_emw_sg = 0.936                      # ... or as equivalent mud weights [sg] (not both forms)
    # frac_emw_sg = 1.184
    # trip_stands = 54                         # stands in the whole trip (default ceil(L_d / stand))
    scatter = "default"                        # or a CSV path (relative to the config's folder)
    speed_thresholds = [0.25, 0.5, 1.0]        # "fraction of time tripping is possible at >= v"

Run it with ``jaxtrip operability CONFIG.toml [--out DIR] [--resume] [--set KEY=VALUE ...]`` or
from Python with :func:`run_operability`. Every ``[operability]`` key, its default and meaning
is in :data:`OPERABILITY_KEYS` (and ``jaxtrip operability --help``):

* ``modes``: hoisting modes compared (``active``, ``constant``, ``constant_cmc``, ``active_cmc``).
* ``Hs``, ``Tp``: the simulated sea-state grid (m, s); every (Hs, Tp) pair is simulated.
* ``speeds``: candidate peak tripping speeds (m/s), strictly increasing, each > 0; each must fit
  the stand at the base ``trip.a_peak`` (:func:`jaxtrip.model.reference.check_reference`).
* ``seeds``: realisations per (mode, Hs, Tp, speed), a count (``run.seed + 0 .. n-1``) or a list.
  Seed ``s`` uses ``jax.random.key(s)`` for the sea and the sensor noise, the same for every
  mode and speed (common random numbers), so differences between modes and speeds are not
  masked by different seas.
* ``epsilon``: the allowed probability that one simulated trip leaves the window, in (0, 1).
* ``confidence``: confidence of the one-sided Clopper-Pearson upper bound, in (0, 1).
* ``criterion``: ``"upper_bound"`` (a speed passes when the Clopper-Pearson upper bound of its
  exceedance probability is <= epsilon) or ``"estimate"`` (when k / n <= epsilon).
* ``dp_below_bar``, ``dp_above_bar``: the pressure window as allowed deviations of the
  bottom-hole pressure below / above its static value (bar, > 0; ``inf`` = no limit on that
  side, not both). Or, mutually exclusive with them:
* ``pore_emw_sg``, ``frac_emw_sg``: the window as pore and fracture equivalent mud weights
  (specific gravity, 1 sg = 1000 kg/m^3), converted with the well's true vertical depth at the
  well bottom, ``TVD = (well.L_d + well.L_bb) cos(well.theta_d)``, and the static bottom-hole
  pressure of the model, ``p_static = p_atm + p_choke + g cos(theta_d) (rho_a L_d + rho_bb
  L_bb)``: ``dp_below = (p_static - p_atm) - rho_pore g TVD`` and ``dp_above = rho_frac g TVD -
  (p_static - p_atm)``; with no choke pressure and one mud density this is ``(rho_mud - rho_pore)
  g TVD`` and ``(rho_frac - rho_mud) g TVD``. The pore EMW must lie below the mud's static
  equivalent density ``(p_static - p_atm) / (g TVD)`` (= ``well.rho_a`` / 1000 sg by default) and
  the fracture EMW above it.
* MPD modes (``active_mpd``, ``constant_mpd``, with ``mpd.rcd = true``): the window is applied to
  each realisation's deviation from its own mode's static bottom-hole pressure, which with MPD
  includes the static choke target ``mpd.p_sp``. That is the window of an MPD operation that
  lightens the mud by ``p_sp / (g TVD)`` so that mud and back-pressure give the conventional
  static pressure; the model keeps the mud and adds ``p_sp`` instead (the lighter mud's smaller
  friction and inertia are not modelled), so the deviations of every mode are compared with the
  same margins.
* ``trip_stands``: stands in the whole trip, for the trip time (default ``ceil(well.L_d /
  trip.stand_length)``, the string length in stands).
* ``scatter``: ``"default"`` (the shipped ``jaxtrip/data/scatter_north_atlantic.csv``) or the
  path of a CSV of the same format (relative paths: the working directory, then the config's
  folder).
* ``tz_gamma``: JONSWAP peak enhancement factor gamma used to convert a Tz scatter diagram to Tp
  (default 3.3; DNV-RP-C205 3.5.5 is valid for 1 <= gamma <= 7).
* ``speed_thresholds``: the speeds v (m/s, > 0) of the table "fraction of time tripping is
  possible at >= v" (default: the candidate speeds).
* ``baseline``: the mode the downtime saving is measured against (default ``"constant"`` when
  listed, else the first mode).
* ``lanes``, ``chunk_size``, ``duration_margin``: passed to each speed's sweep (``[sweep]``
  options of :mod:`jaxtrip.engines.sweep`; defaults as there).

Method
------
1. *Simulation.* One :func:`jaxtrip.engines.sweep.run_sweep` per candidate speed: the base config with
   ``trip.v_peak = v`` and the axes ``mode x Hs x Tp x seeds``, into ``DIR/runs/v_<speed>/``
   (each speed gets its own simulated duration, from the whole ``trip.n_stands``-stand trip
   with its ``trip.t_connection`` s in slips after each stand; the base config's own
   ``v_peak``, ``mode``, ``Hs`` and ``Tp`` are replaced by the candidates and the grid, and every
   scenario is validated before anything is compiled; the base config is validated as it is
   loaded, so its own ``trip.v_peak`` must fit the stand too). ``--resume`` is passed on, so
   an interrupted run loses at most the chunk in progress. No sweep report tables or figures
   are drawn (``tables = figures = []``); each speed's ``summary.csv`` is kept.
2. *Exceedance.* A realisation exceeds the window when its status is not ``ok`` (diverged), or
   ``p_min_rel_bar < -dp_below_bar``, or ``p_max_rel_bar > dp_above_bar``, the extremes of the
   bottom-hole pressure minus static over the whole recorded run (all stands, accelerations,
   connections and the time before and after). Per (mode, Hs, Tp, speed): k exceedances in n
   realisations, the estimate k / n and the one-sided Clopper-Pearson upper bound at
   ``confidence``: the p with ``P(Binomial(n, p) <= k) = 1 - confidence``, i.e. the
   ``confidence`` quantile of Beta(k + 1, n - k) (:func:`clopper_pearson_upper`; 1 for k = n).
   With k = 0 it is ``1 - (1 - confidence)^(1/n)``, so the bound can reach epsilon only when
   ``n >= ln(1 - confidence) / ln(1 - epsilon)`` (:func:`n_needed`: 299 realisations for 1 % at
   95 %); with fewer seeds and ``criterion = "upper_bound"`` no speed can pass (a warning says
   so). Exceedances during the slips phases (the string locked to the heaving rig floor,
   identical for every mode) are counted separately in ``k_slips`` when the summary has them.
3. *Safe speed* (:func:`safe_speeds`): per (mode, Hs, Tp), the fastest candidate v such that v
   and every slower candidate pass the criterion (so a non-monotone count never makes a speed
   safe above one that failed); 0 when the slowest fails ("not operable"). Reported with the
   bound and estimate at v_safe and the slowest failing candidate.
4. *Trip time* at v_safe: ``trip_time_h = trip_stands * (mean trip_time_s / trip.n_stands) /
   3600``, the mean over the realisations of that cell (the simulated trip time includes the
   connections); ``inf`` when v_safe = 0.
5. *Scatter diagram* (:func:`load_scatter`): a CSV, ``#`` comment lines (the source) then a
   header ``Hs_m,Tz_s,occurrences`` or ``Hs_m,Tp_s,occurrences`` (``probability`` instead of
   ``occurrences`` also accepted), one row per bin (bin centres), normalised to probabilities.
   A Tz diagram is converted with the JONSWAP relation of DNV-RP-C205 (3.5.5):
   ``Tz / Tp = 0.6673 + 0.05037 gamma - 0.006230 gamma^2 + 0.0003341 gamma^3`` (0.7777 at gamma =
   3.3, i.e. ``Tp = 1.286 Tz``, :func:`tz_to_tp_factor`). The simulator's own sea is the
   Torsethaugen spectrum; the conversion only places the diagram's bins on the Tp axis.
6. *Mapping bins to the grid* (:func:`map_scatter`, conservative in Hs): a bin takes the safe
   speed and trip time of the grid cell with the smallest simulated Hs >= the bin's Hs and the
   nearest simulated Tp (a tie: the cell with the lower safe speed); bins above the largest
   simulated Hs are not operable (v_safe = 0). Bins outside the simulated Tp range take the
   nearest end (their probability is reported in tables.md).
7. *Downtime* (:func:`downtime_table`), per mode: the fraction of time tripping is possible at
   >= each threshold speed (the probability of the bins with v_safe >= v), the fraction
   operable at all (v_safe > 0) f, the expected trip time when operable (probability-weighted
   over the operable bins) E[T | op], and the expected weather downtime per trip
   ``E[T | op] (1 / f - 1)``: the trip needs E[T | op] of operable time and the weather is
   operable a fraction f of the time, so it takes E[T | op] / f of calendar time. This is a
   stationary model from the marginal scatter diagram: no persistence statistics (the length
   of weather windows and of storms) and no partial trips. The saving is the baseline mode's
   downtime minus each mode's.

Outputs in DIR (default ``results/<config name>/``): ``envelope.csv`` (mode, Hs, Tp,
v_safe_m_s, p_exceed_upper, p_exceed_estimate, n_realisations, k_exceed, stand_time_s,
trip_time_h, first_failing_v_m_s), ``counts.csv`` (mode, Hs, Tp, v_peak, k, n, estimate,
upper_bound, passes, and the exceedances below / above / in slips / diverged),
``downtime.csv`` (one row per mode), ``scatter_mapped.csv`` (each bin with its grid cell and
v_safe per mode), ``tables.md``, ``safe_speed.png``, ``downtime.png``, ``config.resolved.toml``,
``manifest.json`` and ``runs/v_<speed>/`` (each speed's sweep, resumable).

Modules: :mod:`.keys` (the ``[operability]`` keys), :mod:`.window` (the pressure window),
:mod:`.scatter` (scatter diagrams), :mod:`.spec` (:func:`parse_operability`), :mod:`.bounds`
(the Clopper-Pearson bound, scipy), :mod:`.plan` (one sweep per speed), :mod:`.envelope`
(counts and safe speeds), :mod:`.downtime` (scatter mapping and downtime), :mod:`.tables`
(tables.md), :mod:`.figures`, :mod:`.run` (:func:`run_operability`). The command line is
:mod:`jaxtrip.cli.operability`; this package never imports :mod:`jaxtrip.cli`.
"""
from __future__ import annotations

from .bounds import betainc, clopper_pearson_upper, n_needed
from .downtime import downtime_table, map_scatter, threshold_column
from .envelope import count_exceedances, safe_speeds
from .figures import fig_downtime, fig_safe_speed
from .keys import CRITERIA, OPERABILITY_KEYS
from .plan import describe_plan, plan_operability
from .run import OperabilityResult, run_operability
from .scatter import DEFAULT_SCATTER, Scatter, load_scatter, tz_to_tp_factor
from .spec import OperabilitySpec, parse_operability, speed_tag
from .tables import tables_markdown
from .window import BAR, RHO_WATER, pressure_window

__all__ = [
    "BAR",
    "CRITERIA",
    "DEFAULT_SCATTER",
    "OPERABILITY_KEYS",
    "OperabilityResult",
    "OperabilitySpec",
    "RHO_WATER",
    "Scatter",
    "betainc",
    "clopper_pearson_upper",
    "count_exceedances",
    "describe_plan",
    "downtime_table",
    "fig_downtime",
    "fig_safe_speed",
    "load_scatter",
    "map_scatter",
    "n_needed",
    "parse_operability",
    "plan_operability",
    "pressure_window",
    "run_operability",
    "safe_speeds",
    "speed_tag",
    "tables_markdown",
    "threshold_column",
    "tz_to_tp_factor",
]
