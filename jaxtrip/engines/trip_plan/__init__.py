"""The whole trip out, stand by stand: a safe-speed schedule against bit depth, with heave
(``jaxtrip plan``, issue #17).

For each hoisting mode, simulated sea state (Hs, Tp) and bit depth from the base config's
(near TD) up to the surface in bins of ``plan.depth_step``, Monte Carlo trips at each candidate
speed give the safe peak speed by the rule of ``jaxtrip operability`` (the fastest candidate
that passes with every slower one; Clopper-Pearson bound or estimate <= epsilon). The window is
given as pore and fracture equivalent mud weights, so it narrows as the bit comes up (to the
last casing shoe, ``plan.shoe_depth``, if there is one, the hydraulics cased above it); a bin
passes a speed only where both its ends do; the schedule then gives the whole trip's time per
mode and sea state and, with a scatter diagram, the expected weather downtime of the trip::

    # sweeps/trip_plan.toml (abridged): a trip config near TD ...
    "trip.n_stands" = 2
    "trip.t_connection" = 60.0
    "trip.remove_stands" = true     # each pulled stand comes off at its connection
    [well]
    L_d = 1600.0                    # the deepest bit depth
    L_bb = 40.0                     # TD = L_d + L_bb = 1640 m
    # ... plus a [plan] table
    [plan]
    modes = ["active", "constant"]
    Hs = [2.0, 4.0, 6.0, 8.0]
    Tp = [11.0]
    speeds = [0.5, 1.0, 1.5]
    seeds = 30
    pore_emw_sg = 0.96
    frac_emw_sg = 1.16
    shoe_depth = 1000.0             # 9 5/8 in casing to 1000 m, open hole below
    depth_step = 200.0

Every key, its default and meaning: :data:`PLAN_KEYS` (and ``jaxtrip plan --help``).

Method
------
1. *Each depth's well* (:func:`~.depths.depth_wells`): the bit at depth d of a well of total
   depth TD: ``well.L_d = d``, the remaining string (BHA included, hanging from the mud line:
   its length, mass, buoyed weight and static hook load are those of the string still in the
   hole, every stand pulled since TD off; tested by hand) and ``well.L_bb = TD - d``, the hole
   below the bit, a mud column of ``sim.n_bb_cells`` cells (:mod:`jaxtrip.model.well_grid`).
   With a shoe (``plan.shoe_depth``, by default the base config's casing shoe) every depth has
   that casing (``well.casing`` on, ``well.A_c``: the base config's ``well.casing_id`` or the
   default 9 5/8 in 47 lb/ft, ID 8.681 in) from the surface to ``well.shoe_depth = min(shoe,
   d - L_BHA)``, a traced depth axis: the window's geometry is the hydraulics'. The model's
   casing lines the pipe annulus only, so with the bit less than a BHA length below the shoe
   or above it, the BHA's annulus and the hole from the bit down to the shoe keep the open
   hole's ``well.A_w`` (the default 8 1/2 in hole and the 8.681 in casing differ by 4 % in
   area). The lengths are traced, the cell counts static. The
   explicit scheme's CFL limit sets a minimum cell length (the steel wave: 5.2 km/s x sim.dt
   = 37 m at the default step; the mud below the bit about 11 m), so one static count cannot
   span a 200 m and a 1600 m string. The depths are one zipped sweep axis and runs of depths
   share their counts (:func:`~.depths.depth_groups`, greedily from TD): pipe cells from
   ``plan.cell_length`` to twice it in every string of the run, below-bit cells from their
   CFL length to ``plan.cell_length`` (one lumped volume while the hole below the bit is
   shorter than two cells). Each run compiles once and its depths batch in that program
   (the committed case: 8 depths in 4 programs, shared by every sweep).
2. *Sweeps* (:func:`~.plan.plan_trip`), resumable (``--resume``): first a calm-sea one
   (``DIR/runs/calm/``: Hs = 0, one seed, at ``plan.v_swab``, the non-MPD modes) whose window
   mean gives the steady swab per depth; then one per candidate speed (``DIR/runs/v_<speed>/``)
   over mode x Hs x Tp x depth x seeds; with MPD modes, their calm sweep
   (``DIR/runs/calm_mpd/``). Every sweep simulates the slowest speed's duration and records
   its own (``sim.t_record``), so the programs are compiled once. With MPD modes the swab
   model's gains are scaled per depth by the calm sweep's swab (:mod:`.mpd_gains`).
3. *Counts per depth* (:func:`~.schedule.depth_counts`): a realisation exceeds when it diverged
   or its bit-cell pressure deviation (``p_min_rel_bar`` / ``p_max_rel_bar`` of the sweep: the
   pressure under the bit over the whole recorded run, every stand and connection) leaves
   ``[-dp_below(d), +dp_above(d)]`` with ``dp_below = (p_static - p_atm) - rho_pore g TVD``,
   ``dp_above = rho_frac g TVD - (p_static - p_atm)`` and ``p_static - p_atm = p_choke + rho_a g
   TVD`` the static gauge pressure at the window depth (:func:`~.spec.window_depth`): the bit
   while it is in the open hole, the casing shoe (``plan.shoe_depth``) while it is above it.
   In the open hole the bit is the critical point: the swab there is the largest (the annulus
   friction of the whole string) and the window the narrowest of the hole below it. In the
   casing the formation is the open hole below the shoe, which sees the bit's pressure change
   carried down the mud column below the bit, with that column's own waves (amplified towards
   its closed bottom: about 1.2x at the shoe for an 11 s period from the bit at 200 m,
   lossless), so the plan counts the extremes of the column cell holding the shoe
   (``sim.x_watch``, metrics ``p_watch_min_rel`` / ``p_watch_max_rel``) against the shoe's
   margins. A realisation that did not do what was asked (a stand short of its plan, the
   drive limited, the MPD topside at a limit: any status but ``ok``) is an exceedance too. An
   MPD mode's window is its own (:mod:`.mpd_design`): the MPD well's design mud
   (``plan.mpd_mud_sg``) under a surface back-pressure that follows the bit depth, set to
   centre the static pressure in the window over the open hole (the shoe, the window depth,
   TD; ``mpd.p_sp`` a depth axis of the sweeps), with the pore margin if the back-pressure
   were lost.
4. *Schedule* (:func:`~.schedule.schedule_table`): per (mode, Hs, Tp) and bin (from its depth
   up to the next: :class:`~.depths.DepthBin`) the safe speed over the whole bin, the fastest
   candidate safe with every slower one at both its ends (:func:`~.depths.bin_ends`: the
   bins share their ends, so N bins cost N simulated depths; the last bin, above the
   shallowest depth the string grid takes, at its depth alone). Between the ends the window
   and the swab change about linearly with depth, so their worst is at an end: below the
   shoe the shallower (the window shrinks by 1.96 bar per 200 m in the committed case, the
   swab by about 0.9 bar), and the shoe, where the window stops shrinking, is always an end
   (:func:`~.depths.with_shoe`). Also the end that governs, the least margin left, the
   calm-sea steady swab, the worst deviations at the bin's speed, the stand time.
5. *Trip time* (:func:`~.schedule.trip_time_table`): the sum over the bins of (stands in the
   bin) x (stand time at that bin's safe speed); inf ("not operable") when a bin has none.
6. *Downtime* (:func:`~.schedule.plan_downtime`): the scatter bins mapped onto the simulated
   sea states as in ``jaxtrip operability`` (smallest simulated Hs >= the bin's, nearest Tp;
   above the largest simulated Hs not operable); the fraction of time the whole trip is
   operable f, E[T | operable] and the expected downtime E[T | op] (1/f - 1), memoryless;
   with ``plan.hindcast`` (default ``"synthetic"``: a persistent series from the scatter
   diagram, :mod:`jaxtrip.engines.operability.weather`) also the waiting on weather with
   persistence: the mean time until a window of the trip's length opens.

Outputs in DIR (default ``results/<config name>/``): ``schedule.csv`` (one row per bin: mode, Hs,
Tp, bit_depth_m, bin_top_m, v_safe_m_s, v_safe_depth_m_s, governing_depth_m, spare_bar,
swab_steady_bar, p_min_rel_bar, p_max_rel_bar, window_depth_m, dp_below_bar, dp_above_bar,
stand_time_s, bin_stands, n_realisations, k_exceed, mpd_gain_scale, the EMW columns and
v_steady_m_s, the steady chart's trip-out limit; with MPD modes
mpd_setpoint_bar, mpd_margin_no_bp_bar), ``steady_speed.csv`` / ``steady_speed.png`` (the steady
surge/swab chart, :mod:`.steady_chart`), ``trip_time.csv`` (mode,
Hs, Tp, trip_time_h, operable, v_safe_min_m_s, slowest_depth_m), ``counts.csv``,
``downtime.csv``, ``tables.md``, ``schedule.png``, ``emw.png``, ``trip_time.png``, ``config.resolved.toml``,
``manifest.json``, ``runs/`` (the resumable sweeps).

Modules: :mod:`.keys`, :mod:`.depths`, :mod:`.spec` (:func:`parse_plan`), :mod:`.mpd_gains`, :mod:`.plan`,
:mod:`.schedule`, :mod:`.report`, :mod:`.run` (:func:`run_trip_plan`). The command line is
:mod:`jaxtrip.cli.plan`; this package never imports :mod:`jaxtrip.cli`.
"""
from __future__ import annotations

from .depths import DepthBin, bin_ends, depth_bins, depth_groups, depth_wells, with_shoe
from .keys import PLAN_KEYS
from .mpd_gains import depth_gains, gain_scales
from .plan import describe_plan, plan_trip
from .run import TripPlanResult, replanned, run_trip_plan
from .schedule import depth_counts, plan_downtime, schedule_table, trip_time_table
from .spec import TABLE, PlanSpec, parse_plan, window_bar, window_depth

__all__ = ["DepthBin", "PLAN_KEYS", "PlanSpec", "TABLE", "TripPlanResult", "bin_ends", "depth_bins", "depth_counts",
           "depth_gains", "depth_groups", "depth_wells", "gain_scales",
           "describe_plan", "parse_plan", "plan_downtime", "plan_trip", "replanned", "run_trip_plan", "schedule_table",
           "trip_time_table", "window_bar", "window_depth", "with_shoe"]
