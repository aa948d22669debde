"""The columns of a sweep's outputs: the leading and metric columns of ``summary.csv``, the
axis labels of the figures, and the raw metrics of :func:`jaxtrip.model.trip.simulate_trip` the
compiled function returns (their order is part of the fingerprint). The units of the summary
columns live in the report layer (:data:`jaxtrip.report.tables.UNITS`)."""
from __future__ import annotations


#: Metric columns of summary.csv (chi_* and rms_hold_bar added for position-hold sweeps).
METRIC_COLUMNS = ("dp_bh_bar", "dp_detrended_bar", "rms_persist_bar", "p_min_rel_bar", "p_max_rel_bar", "p_abs_min_bar", "peak_power_kW",
                  "saturated_frac", "bit_travel_m", "travel_frac_min", "trip_time_s", "trip_time_plan_s", "t1_s", "t2_s")
#: The bottom-hole pressure as an equivalent mud weight (sg = 1000 kg/m^3, and ppg) at the
#: bottom's TVD: static, and static + p_min_rel / p_max_rel (the run's lowest and highest).
EMW_COLUMNS = ("emw_static_sg", "emw_min_sg", "emw_max_sg", "emw_min_ppg", "emw_max_ppg")
#: The leading columns of summary.csv.
SUMMARY_COLUMNS = ("scenario", "mode", "v_peak", "a_peak", "Hs", "Tp", "seed", "zeta", "omega_b")


_LABELS = {"dp_bh_bar": "bottom-hole pressure variation dp [bar]",
           "dp_detrended_bar": "dp with the window's linear trend removed [bar]",
           "emw_min_sg": "lowest bottom-hole EMW [sg]", "emw_max_sg": "highest bottom-hole EMW [sg]",
           "rms_persist_bar": "rms persistence [bar]", "p_min_rel_bar": "min p_bh - p_static [bar]",
           "p_max_rel_bar": "max p_bh - p_static [bar]", "peak_power_kW": "peak motor power [kW]",
           "p_watch_min_rel_bar": "min deviation at sim.x_watch [bar]",
           "p_watch_max_rel_bar": "max deviation at sim.x_watch [bar]",
           "p_abs_min_bar": "lowest absolute pressure in the mud [bar]",
           "saturated_frac": "saturated fraction [-]", "bit_travel_m": "bit travel [m]",
           "trip_time_s": "trip time, achieved [s]", "trip_time_plan_s": "trip time, planned [s]",
           "travel_frac_min": "smallest stand's hoisted distance / plan [-]", "rms_hold_bar": "rms of p_bh about its mean [bar]",
           "Hs": "significant wave height Hs [m]", "a_peak": "peak tripping acceleration a_peak [m/s^2]",
           "v_peak": "peak tripping velocity v_peak [m/s]",
           "p_slips_swing_bar": "in-slips p_bh swing (max - min) [bar]"}
# raw metrics of simulate_trip taken into the summary, in this order
_RAW = ("dp_bh", "dp_detrended", "rms_persist", "p_min_rel", "p_max_rel", "peak_power", "saturated_frac", "bit_travel",
        "trip_time", "t1", "t2", "p_static", "diverged", "p_slips_min_rel", "p_slips_max_rel", "p_abs_min",
        "p_win_mean_rel", "p_watch_min_rel", "p_watch_max_rel", "travel_frac_min", "trip_time_plan")
# ... and those of the MPD topside, when a group compiles it in (mpd.rcd; NaN in non-MPD modes)
_MPD_RAW = ("choke_p_max", "choke_p_min", "bpp_q_max", "mpd_saturated_frac", "relief_open_s", "choke_limit_s")
#: The MPD columns of summary.csv (sweeps with mpd.rcd), from :data:`_MPD_RAW`.
MPD_COLUMNS = ("choke_p_max_bar", "choke_p_min_bar", "bpp_q_max_m3_s", "mpd_saturated_frac", "relief_open_s",
               "choke_limit_s")
