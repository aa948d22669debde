"""Issue 14 [Usability], figures: a user's title is a prefix, constant hoisting draws no
heave-filter or estimate lines, and ``jaxtrip compare`` overlays several runs (from the
committed simulate folders, so nothing is computed here)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from jaxtrip import cli
from jaxtrip.engines.compare import PANELS, compare_runs
from engine_configs import load_config
from jaxtrip.io import read_trace_csv
from jaxtrip.engines.runs import figure_title, trip_figure

ROOT = Path(__file__).resolve().parents[1]


def _labels(panels) -> list[str]:
    return [e[0] for p in panels for e in p["series"]]


def test_user_title_is_a_prefix_of_the_automatic_one():
    cfg = load_config(ROOT / "sweeps" / "ch7_active.toml")
    rec = read_trace_csv(ROOT / "results" / "ch7_active" / "trace.csv")
    _, auto = trip_figure(rec, cfg)
    assert "mode active" in auto and "Hs 6 m" in auto and f"seed {cfg.seed}" in auto
    mine = cfg.replace(title="Well A-12, 8.5 in section")
    assert figure_title(mine, auto) == f"Well A-12, 8.5 in section: {auto}"
    assert figure_title(cfg.replace(title=None), auto) == auto


def test_constant_mode_draws_no_heave_filter_or_estimate_lines():
    rec = read_trace_csv(ROOT / "results" / "ch7_constant" / "trace.csv")
    constant = load_config(ROOT / "sweeps" / "ch7_constant.toml")
    active = load_config(ROOT / "sweeps" / "ch7_active.toml")
    lc, la = _labels(trip_figure(rec, constant)[0]), _labels(trip_figure(rec, active)[0])
    assert "heave filter" not in lc and "estimated" not in lc and "reference" in lc
    assert "heave filter" in la and "estimated" in la


def test_compare_overlays_runs_and_refuses_a_folder_without_trace(tmp_path, capsys):
    runs = [ROOT / "results" / "ch7_active", ROOT / "results" / "ch7_constant"]
    out = compare_runs(runs, tmp_path / "cmp.png")
    assert out.is_file() and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    assert {c for c, _, _ in PANELS} <= set(read_trace_csv(runs[0] / "trace.csv"))
    assert cli.main(["compare", *map(str, runs), "--out", str(tmp_path / "c2.png"), "-q"]) == 0
    assert (tmp_path / "c2.png").is_file()
    capsys.readouterr()
    assert cli.main(["compare", str(runs[0]), str(ROOT / "results" / "table_8_2"), "--out",
                     str(tmp_path / "c3.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "holds no trace.csv" in err and not (tmp_path / "c3.png").exists()
    assert cli.main(["compare", *map(str, runs), "--label", "only one", "--out", str(tmp_path / "c4.png")]) == 2
    assert "give one label per run (2 runs)" in capsys.readouterr().err
    assert np.isfinite(read_trace_csv(runs[1] / "trace.csv")["p_bh_rel_bar"]).all()


def test_compare_draws_the_mpd_panels_and_a_time_range(tmp_path, capsys):
    """An MPD run (the committed Hs 8 m connection) switches compare to the managed-pressure
    panels; the open-top run's trace has no topside columns (its choke is cut off: they would
    be NaN throughout, and no CSV holds NaN as a number), and a time
    range keeps only that part; a reversed range is one line, exit 2."""
    from jaxtrip.engines.compare import MPD_PANELS

    runs = [ROOT / "results" / "mpd_connection" / m for m in ("active", "active_mpd")]
    open_top, sealed = (read_trace_csv(r / "trace.csv") for r in runs)
    assert {c for c, _, _ in MPD_PANELS} <= set(sealed)
    assert "p_choke_bar" not in open_top and np.isfinite(sealed["p_choke_bar"]).all()
    assert "q_ann_top_m3_s" in open_top and np.isfinite(open_top["q_ann_top_m3_s"]).all()
    out = compare_runs(runs, tmp_path / "mpd.png", t_range=(40.0, 106.0))
    assert out.is_file() and out.stat().st_size > 20_000
    assert cli.main(["compare", *map(str, runs), "--t-range", "90", "50", "--out", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "'--t-range'" in err and not (tmp_path / "x.png").exists()


def test_the_trip_figure_marks_the_window_the_drive_limit_and_an_emw_axis(tmp_path):
    """Panel (e) shades [t1, t2] with its dp and carries an EMW axis on which a zero deviation
    reads the mud's own density in sg (hydrostatics: p_static = rho_a g TVD with an open
    annulus top); panel (d) shades where the drive is at its power or voltage limit."""
    import json

    cfg = load_config(ROOT / "sweeps" / "ch7_active.toml")
    rec = read_trace_csv(ROOT / "results" / "ch7_active" / "trace.csv")
    summary = json.loads((ROOT / "results" / "ch7_active" / "metrics.json").read_text())
    panels, _ = trip_figure(rec, cfg, summary)
    power, pressure = panels[3], panels[4]
    (t1, t2, label), = pressure["spans"]
    assert (t1, t2) == (summary["t1_s"], summary["t2_s"]) and f"dp = {summary['dp_bh_bar']:.2f} bar" in label
    name, forward, inverse = pressure["secondary_y"]
    assert name == "EMW at the bit [sg]"
    assert forward(0.0) == pytest.approx(float(cfg.params.well.rho_a) / 1000.0, rel=1e-12)
    assert inverse(forward(-7.5)) == pytest.approx(-7.5)
    (mask, what), = power["where"]
    limited = (rec["power_kW"] >= 0.995 * float(cfg.params.control.P_max) / 1e3) | \
        (np.abs(rec["u_V"]) >= 0.995 * float(cfg.params.control.u_max))
    assert np.array_equal(mask, limited) and "limit" in what
    from jaxtrip.report.plotting import plot_panels

    long = "Well A-12, 8.5 in section, a title that is far too long for one line: " + "x" * 10
    out = plot_panels(tmp_path / "t.png", rec["t_s"], panels, title=long)
    assert out.stat().st_size > 50_000


def test_compare_labels_say_what_differs_once():
    from jaxtrip.engines.compare import _labels

    labels, shared = _labels([ROOT / "results" / "ch7_active", ROOT / "results" / "ch7_constant"])
    assert labels == ["ch7_active", "ch7_constant"]            # the mode is already in the name
    assert shared == "Hs 6 m, Tp 12 s, seed 1"


def test_a_long_title_is_wrapped_after_commas():
    from jaxtrip.report.plotting import _wrapped

    title = "Well A-12, 8.5 in section: Trip, mode active: Hs 6 m, Tp 12 s, v_peak 1 m/s, a_peak 0.25 m/s^2, seed 1"
    lines = _wrapped(title, 60).split("\n")
    assert len(lines) == 2 and all(len(x) <= 60 for x in lines) and " ".join(lines) == title
    assert all(x.endswith((",", ":")) for x in lines[:-1])             # "Tp 12 s" stays whole
    assert _wrapped("short", 60) == "short"
