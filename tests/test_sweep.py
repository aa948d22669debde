"""Sweeps: grid expansion, validation, statistics, chunked / sharded / distributed / resumed runs.

The simulations are tiny (16 cells, a 10 m stand at 1 m/s, 20 s runs, 2 lanes) and every
in-process run of the base sweep reuses one compiled function (jaxtrip.engines.sweep caches them by
static signature; every numeric parameter is an input, so changing values never recompiles).
"""
from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jaxtrip import cli
from jaxtrip.engines import sweep as S
from jaxtrip.config import ConfigError
from engine_configs import config_from_dict, load_config

BASE = """\
n_cells = 16
duration = 20.0
v_peak = 1.0
a_peak = 1.0
trip.stand_length = 10.0

[run]
seed = 5

[sweep]
mode = ["active", "constant"]
Hs = [0.0, 6.0]
twin = true
lanes = 2
duration_margin = 2.0
"""
METRICS = ["dp_bh_bar", "rms_persist_bar", "p_min_rel_bar", "p_max_rel_bar", "peak_power_kW", "saturated_frac",
           "bit_travel_m", "trip_time_s"]
ENV = {**os.environ, "JAX_PLATFORMS": "cpu"}


def write(tmp_path, text, name="tiny.toml"):
    p = Path(tmp_path) / name
    p.write_text(text)
    return p


def cfg_of(text, overrides=()):
    import tomllib

    return config_from_dict(tomllib.loads(text), name="tiny", overrides=list(overrides))


def read_summary(path):
    return pd.read_csv(path, keep_default_na=True)


@pytest.fixture(scope="module")
def base_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    write(d, BASE)
    return d


@pytest.fixture(scope="module")
def full(base_dir):
    """The base sweep in one chunk: (summary DataFrame, output folder)."""
    cfg = load_config(base_dir / "tiny.toml")
    out = base_dir / "full"
    df = S.run_sweep(cfg, out, chunk_size=64, progress=False)
    return df, out


# ----------------------------------------------------------------------------------------------
# grid expansion

def test_grid_product_order_and_columns():
    cfg = cfg_of(BASE, ["sweep.seeds=3", "sweep.v_peak=[0.5, 1.0]"])
    g = S.expand_grid(cfg)
    assert len(g) == 2 * 2 * 2 * 3
    assert list(g.columns[:8]) == ["mode", "v_peak", "a_peak", "Hs", "Tp", "seed", "zeta", "omega_b"]
    # axes in written order (mode slowest), seeds last and fastest, counted from run.seed
    assert g["seed"].tolist()[:4] == [5, 6, 7, 5]
    assert g["mode"].tolist()[:12] == ["active"] * 12
    first = g.iloc[0]
    assert (first["mode"], first["Hs"], first["v_peak"]) == ("active", 0.0, 0.5)
    assert g.iloc[3]["v_peak"] == 1.0 and g.iloc[6]["Hs"] == 6.0
    # unswept named axes carry the base values
    assert set(g["a_peak"]) == {1.0} and set(g["Tp"]) == {12.0} and set(g["zeta"]) == {1.0}


def test_zip_seed_list_aliases_and_dotted_axes():
    text = BASE + 'Tp = [10.0, 12.0]\nzip = [["Hs", "Tp"]]\nseeds = [3, 9]\n[sweep.well]\ntau_0 = [4.0, 6.0]\n'
    g = S.expand_grid(cfg_of(text))
    assert len(g) == 2 * 2 * 2 * 2
    assert sorted(set(zip(g["Hs"], g["Tp"]))) == [(0.0, 10.0), (6.0, 12.0)]
    assert set(g["seed"]) == {3, 9} and "well.tau_0" in g.columns
    # dotted name of a named axis -> the named column; a single zip group may be a flat list
    g2 = S.expand_grid(cfg_of(BASE.replace("Hs = [0.0, 6.0]", '"waves.Hs" = [0.0, 6.0]\nTp = [8.0, 9.0]')
                              + 'zip = ["waves.Hs", "Tp"]\n'))
    assert len(g2) == 4 and sorted(set(zip(g2["Hs"], g2["Tp"]))) == [(0.0, 8.0), (6.0, 9.0)]
    # a scalar is a one-value axis; mode flags follow the mode column
    g3 = S.expand_grid(cfg_of(BASE.replace('mode = ["active", "constant"]', 'mode = "constant_cmc"')))
    assert set(g3["mode"]) == {"constant_cmc"} and len(g3) == 2


def test_plan_groups_static_axes_and_durations():
    plan = S.plan_sweep(cfg_of(BASE, ["sweep.sim.n_cells=[16, 8]"]))
    assert len(plan.groups) == 2 and [g.statics for g in plan.groups] == [{"sim.n_cells": 16}, {"sim.n_cells": 8}]
    assert all(g.duration == 20.0 for g in plan.groups)     # explicit duration is a lower bound
    # the duration covers the slowest trip: t3 = 2 + 10/0.5 + 0.5*3.49 ... with a margin
    cfg = cfg_of(BASE.replace("duration = 20.0\n", ""), ["sweep.v_peak=[0.5, 1.0]"])
    plan = S.plan_sweep(cfg)
    from jaxtrip.model.reference import make_reference
    t3 = float(make_reference(cfg.params.trip.__class__(v_peak=0.5, a_peak=1.0, stand_length=10.0)).t3)
    assert plan.groups[0].duration == math.ceil(t3 + 2.0)
    assert plan.twin and plan.tables == ("table_8_2", "persistence")


# ----------------------------------------------------------------------------------------------
# invalid configs: one message naming the key, before any compile

@pytest.mark.parametrize("sets, message", [
    (["sweep.Hss=[1.0]"], "unknown key 'sweep.Hss' = [1.0]; did you mean 'sweep.Hs'?"),
    (['sweep.Hs=["a"]'], "'sweep.Hs' = \"a\": expected a number, got a string"),
    (["sweep.Tp=[]"], "'sweep.Tp' = []: empty axis"),
    (["sweep.v_peak=[-1.0]"], "'sweep.v_peak' = -1.0: must be >= 0 m/s"),
    (['sweep.mode=["passive"]'], "'sweep.mode' = \"passive\": unknown mode"),
    (["sweep.seeds=0"], "'sweep.seeds' = 0: must be an integer >= 1"),
    (["sweep.seeds=[]"], "'sweep.seeds' = []: empty list: give at least one seed"),
    (["sweep.seeds=[1, 1]"], "'sweep.seeds' = [1, 1]: seeds must be distinct"),
    (["sweep.chunk_size=0"], "'sweep.chunk_size' = 0: must be an integer >= 1"),
    (['sweep.twin="yes"'], "'sweep.twin' = \"yes\": expected true or false"),
    (['sweep.tables=["table_9"]'], "'sweep.tables' = \"table_9\": unknown report"),
    (["sweep.Tp=[10.0, 11.0, 12.0]", 'sweep.zip=[["Hs", "Tp"]]'],
     "'sweep.zip' = [\"Hs\", \"Tp\"]: zipped axes need equal lengths"),
    (['sweep.zip=[["Hs", "Tpp"]]'], "'sweep.zip' = \"Tpp\": names no axis of this sweep"),
    (["sweep.well.tau_0=[true]"], "'sweep.well.tau_0' = true: expected a number, got a boolean"),
    (["sweep.sim.n_cells=[16.5]"], "'sweep.sim.n_cells' = 16.5: expected an integer"),
    (["sweep.control.active=[0.0, 1.0]"], "'sweep.control.active' = [0.0, 1.0]: a mode axis and control.active"),
])
def test_invalid_sweep_tables(sets, message):
    with pytest.raises(ConfigError) as ei:
        S.plan_sweep(cfg_of(BASE, sets))
    assert str(ei.value).startswith(message), str(ei.value)


def test_invalid_negative_wave_height():
    with pytest.raises(ConfigError) as ei:
        S.plan_sweep(cfg_of(BASE.replace("Hs = [0.0, 6.0]", "Hs = [6.0, -2.0]")))
    assert str(ei.value) == "'sweep.Hs' = -2.0: must be >= 0 m (waves.Hs)"


def test_invalid_unstable_time_step():
    with pytest.raises(ConfigError) as ei:
        S.plan_sweep(cfg_of(BASE, ["sweep.sim.dt=[0.005, 0.05]"]))
    e = ei.value
    assert e.key == "sim.dt" and e.value == 0.05 and "Courant" in str(e) and "sim.dt = 0.05" in str(e)


def test_invalid_reference_and_cross_checks():
    with pytest.raises(ConfigError) as ei:
        S.plan_sweep(cfg_of(BASE, ["sweep.v_peak=[1.0, 3.0]"]))
    assert ei.value.key.startswith("trip.") and "too short" in str(ei.value) and "v_peak = 3.0" in str(ei.value)
    with pytest.raises(ConfigError) as ei:          # cross-field check of jaxtrip.config per scenario
        S.plan_sweep(cfg_of(BASE, ["sweep.well.L_bha=[100.0, 2000.0]"]))
    assert ei.value.key == "well.L_bha" and "shorter than the string" in str(ei.value)
    with pytest.raises(ConfigError) as ei:
        S.plan_sweep(cfg_of(BASE.split("[sweep]")[0]))
    assert "needs a [sweep] table" in str(ei.value)


def test_cli_invalid_config_exit_2_without_compiling(tmp_path, capsys):
    p = write(tmp_path, BASE + "Hs_max = 3.0\n", "bad.toml")
    t0 = time.perf_counter()
    assert cli.main(["sweep", str(p), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: unknown key 'sweep.Hs_max' = 3.0") and "Traceback" not in err
    assert time.perf_counter() - t0 < 5 and not (tmp_path / "o").exists()
    assert cli.main(["sweep", str(p), "--set", "sweep.Hs_max=[1]", "--set", "sweep.Hs=[-1.0]"]) == 2
    assert capsys.readouterr().err.startswith("error: 'sweep.Hs' = -1.0: must be >= 0 m")
    good = write(tmp_path, BASE, "good.toml")
    assert cli.main(["sweep", str(good), "--dry-run"]) == 0
    assert "4 scenarios" in capsys.readouterr().out


def test_dry_run_probe_measures_the_program_and_writes_nothing(tmp_path, capsys):
    """``sweep --dry-run --probe`` through the CLI: the sweep's one program compiled (or read
    back) and one chunk computed; the estimate names the probe as its source, at a positive
    rate, and --out stays empty."""
    good = write(tmp_path, BASE, "good.toml")
    out = tmp_path / "o"
    assert cli.main(["sweep", str(good), "--out", str(out), "--dry-run", "--probe", "--no-cache"]) == 0
    cap = capsys.readouterr()
    line = next(x for x in cap.out.splitlines() if "estimate:" in x)
    assert "source: --probe: 1 program(s), one chunk each (4 scenarios in" in line
    rate = float(line.split(" at ")[1].split(" scenario-steps/s")[0])
    assert rate > 0 and "probing program 1 of 1: 16 cells, twin" in cap.err
    assert not out.exists() or not any(out.iterdir())


# ----------------------------------------------------------------------------------------------
# statistics on synthetic data

def test_t_quantile_against_scipy():
    st = pytest.importorskip("scipy.stats")
    for df in [1, 2, 3, 4, 5, 7, 10, 19, 30, 99, 1000]:
        assert S.t_quantile(0.975, df) == pytest.approx(st.t.ppf(0.975, df), rel=1e-9)
    assert S.t_quantile(0.025, 6) == pytest.approx(st.t.ppf(0.025, 6), rel=1e-9)
    assert S.t_quantile(0.975, 5000.0) == pytest.approx(st.t.ppf(0.975, 5000), rel=1e-6)


def test_cell_stats_known_answers():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, np.nan])   # NaN = a diverged seed, left out
    s = S.cell_stats(x)
    assert s["n"] == 5 and s["mean"] == 3.0 and s["std"] == pytest.approx(math.sqrt(2.5))
    assert s["ci95"] == pytest.approx(2.7764451 * math.sqrt(2.5) / math.sqrt(5), rel=1e-4)
    assert s["p95"] == pytest.approx(4.8) and (s["min"], s["max"]) == (1.0, 5.0)
    one = S.cell_stats([2.0])
    assert one["mean"] == 2.0 and math.isnan(one["std"]) and math.isnan(one["ci95"]) and one["p95"] == 2.0
    assert S.cell_stats([np.nan])["n"] == 0
    # coverage: the 95 % CI of the mean of normal samples covers the true mean ~95 % of the time
    rng = np.random.default_rng(0)
    samples = rng.normal(1.0, 2.0, (4000, 8))
    cover = np.mean([abs(s.mean() - 1.0) <= S.cell_stats(s)["ci95"] for s in samples])
    assert 0.94 < cover < 0.96


def synthetic_summary(n_seeds=4):
    rows = []
    rng = np.random.default_rng(1)
    for mode in ["active", "constant"]:
        for vp in [0.5, 1.0]:
            for hs in [0.0, 6.0, 10.0]:
                for s in range(n_seeds):
                    dp = (1.0 if mode == "active" else 2.0) * (1.0 + hs) + vp + 0.1 * rng.standard_normal()
                    rows.append(dict(mode=mode, v_peak=vp, a_peak=0.25, Hs=hs, Tp=12.0, seed=s, zeta=1.0, omega_b=8.0,
                                     dp_bh_bar=dp, rms_persist_bar=0.1 * hs, p_min_rel_bar=-dp, p_max_rel_bar=0.0,
                                     peak_power_kW=1000.0, saturated_frac=0.0, bit_travel_m=30.0, trip_time_s=60.0,
                                     t1_s=10.0, t2_s=50.0, status="ok"))
    df = pd.DataFrame(rows)
    df.loc[0, ["dp_bh_bar", "rms_persist_bar"]] = np.nan
    df.loc[0, "status"] = "diverged"
    return df


def test_summarise_tables_on_synthetic_data():
    df = synthetic_summary()
    t = S.summarise(df, ["table_8_2", "persistence"])
    cells = t["cells"]
    c = cells[(cells["metric"] == "dp_bh_bar") & (cells["mode"] == "active") & (cells["v_peak"] == 0.5)
              & (cells["Hs"] == 0.0)].iloc[0]
    vals = df[(df["mode"] == "active") & (df["v_peak"] == 0.5) & (df["Hs"] == 0.0)]["dp_bh_bar"].dropna()
    assert c["n"] == 3 and c["n_diverged"] == 1 and c["mean"] == pytest.approx(vals.mean())
    assert c["std"] == pytest.approx(vals.std(ddof=1)) and c["p95"] == pytest.approx(np.percentile(vals, 95))
    piv = t["table_8_2"]
    assert list(piv.index) == [0.0, 6.0, 10.0] and piv.columns.names == ["v_peak", "mode"]
    assert piv.loc[6.0, (1.0, "constant")] == pytest.approx(
        df[(df["mode"] == "constant") & (df["v_peak"] == 1.0) & (df["Hs"] == 6.0)]["dp_bh_bar"].mean())
    assert t["persistence"].loc[10.0, (0.5, "active")] == pytest.approx(1.0)
    md = S.tables_markdown(t, df, "Synthetic")
    assert md.startswith("# Synthetic") and "cf. thesis Table 8.2" in md and "| Hs [m] |" in md
    assert "v_peak = 0.5, mode = active" in md and " ± " in md and "### dp_bh_bar [bar]" in md


def test_quadratic_fit_and_acceleration_report(tmp_path):
    a = np.linspace(0.05, 1.0, 20)
    fit = S.quadratic_fit(a, 2.0 + 3.0 * a + 4.0 * a * a)
    assert (fit["c0"], fit["c1"], fit["c2"]) == pytest.approx((2.0, 3.0, 4.0)) and fit["r2"] == pytest.approx(1.0)
    df = pd.DataFrame(dict(mode="active", v_peak=1.0, a_peak=np.repeat(a, 2), Hs=6.0, Tp=12.0,
                           seed=np.tile([0, 1], 20), zeta=1.0, omega_b=8.0, status="ok",
                           **{"trip.stand_length": 30.0 + 3.5 / np.repeat(a, 2)},
                           dp_bh_bar=1.0 + 5.0 * np.repeat(a, 2) ** 2 + np.tile([-0.01, 0.01], 20)))
    fits = S.quadratic_fits(df)             # stand_length is zipped with a_peak: not a separate line
    assert len(fits) == 1 and fits[0]["c2"] == pytest.approx(5.0, rel=1e-2) and fits[0]["n"] == 40
    paths = S.write_figures(df, tmp_path, ["acceleration"])
    assert [p.name for p in paths] == ["fig_8_4_dp_vs_acceleration.png"] and paths[0].stat().st_size > 10_000


# ----------------------------------------------------------------------------------------------
# end to end (one compiled function shared by the tests below)

def test_outputs(full):
    df, out = full
    assert len(df) == 4 and (df["status"] == "ok").all()
    for c in list(S.SUMMARY_COLUMNS) + METRICS + ["status"]:
        assert c in df.columns
    csv = read_summary(out / "summary.csv")
    assert list(csv.columns) == list(df.columns)
    assert np.array_equal(csv[METRICS].to_numpy(), df[METRICS].to_numpy().astype(float))
    pytest.importorskip("pyarrow")
    pq = pd.read_parquet(out / "summary.parquet")
    assert list(pq.columns) == list(df.columns) and np.array_equal(pq[METRICS].to_numpy(), df[METRICS].to_numpy())
    md = (out / "tables.md").read_text()
    assert "cf. thesis Table 8.2" in md and "rms persistence" in md
    # one seed per cell: the cells' values in one table, no statistics that would repeat them
    assert "## Cell values (one seed per cell)" in md and "P95" not in md and "95% CI" not in md
    assert md.count("\n| active | 0 |") == 1 and "| dp_detrended_bar [bar] |" in md
    for fig in ("fig_8_3_dp_vs_Hs.png", "fig_8_6_rms_persistence.png"):
        assert (out / fig).stat().st_size > 10_000
    resolved = load_config(out / "config.resolved.toml")
    assert resolved.table("sweep")["Hs"] == [0.0, 6.0] and resolved.params.sim.n_cells == 16
    man = json.loads((out / "manifest.json").read_text())
    for k in ("jaxtrip_version", "git_commit", "jax_version", "devices", "default_dtype", "wall_time_s",
              "scenarios_per_s", "peak_rss_MB", "n_scenarios", "fingerprint"):
        assert k in man, k
    assert man["n_scenarios"] == 4 and man["lanes"] == 2 and man["groups"][0]["duration_s"] == 20.0
    assert sorted(p.name for p in (out / "chunks").iterdir()) == ["chunk_00000.npz", "fingerprint.json"]
    assert not [p for p in out.rglob("*.tmp")]
    # metric sanity: the trip is done, the bit travelled the stand, the windows are the reference's
    assert np.allclose(df["bit_travel_m"], 10.0, atol=1.0) and (df["dp_bh_bar"] > 0).all()
    assert np.allclose(df["t2_s"] - df["t1_s"], 10.0 / 1.0 - (df["t1_s"] - 2.0), atol=1e-3)


def test_twin_uses_identical_noise(full):
    df, _ = full
    calm = df[df["Hs"] == 0.0]
    # no waves: the twin (same seed, same sensor noise, no waves) is the same run -> 0 (simulate_trip
    # floors the rms at 1e-15 Pa to keep its gradient finite)
    assert len(calm) == 2 and (calm["rms_persist_bar"] < 1.01e-20).all()
    assert (df[df["Hs"] == 6.0]["rms_persist_bar"] > 0.01).all()


def test_matches_simulate_trip(full):
    """The sweep's row equals a direct simulate_trip run of that scenario (to float32 noise:
    a different compiled graph), with the units of the summary."""
    import jax

    from jaxtrip.config import set_params
    from jaxtrip.model.params import MODES
    from jaxtrip.model.trip import simulate_trip

    df, out = full
    row = df.iloc[3]
    cfg = load_config(out.parent / "tiny.toml")
    act, cmc = MODES[row["mode"]]
    p = set_params(cfg.params, {"waves.Hs": float(row["Hs"]), "control.active": act, "control.cmc_free": cmc,
                                "sim.duration": float(row["duration_s"])})
    m, _ = jax.jit(lambda q, k: simulate_trip(q, k, twin=True))(p, jax.random.key(int(row["seed"])))
    assert row["dp_bh_bar"] == pytest.approx(float(m["dp_bh"]) / 1e5, rel=2e-3)
    assert row["rms_persist_bar"] == pytest.approx(float(m["rms_persist"]) / 1e5, rel=2e-2)
    assert row["peak_power_kW"] == pytest.approx(float(m["peak_power"]) / 1e3, rel=2e-3)
    assert row["trip_time_s"] == pytest.approx(float(m["trip_time"]), rel=1e-6)
    assert row["bit_travel_m"] == pytest.approx(float(m["bit_travel"]), rel=1e-3)


def test_chunked_equals_unchunked(full, base_dir):
    df, _ = full
    cfg = load_config(base_dir / "tiny.toml")
    chunked = S.run_sweep(cfg, base_dir / "chunked", chunk_size=1, progress=False)
    assert len(list((base_dir / "chunked" / "chunks").glob("chunk_*.npz"))) == 4
    pd.testing.assert_frame_equal(chunked, df, check_exact=True)


def test_resume_after_crash(full, base_dir, capsys):
    df, _ = full
    cfg = load_config(base_dir / "tiny.toml")
    out = base_dir / "resumed"
    assert S.run_sweep(cfg, out, chunk_size=1, progress=False, max_chunks=2) is None   # "crash" after 2 chunks
    chunks = out / "chunks"
    assert sorted(p.name for p in chunks.glob("chunk_*.npz")) == ["chunk_00000.npz", "chunk_00001.npz"]
    assert not (out / "summary.csv").exists()
    (chunks / ".chunk_00002.npz.abc.tmp").write_bytes(b"half a file")       # killed mid-write (kill -9)
    (chunks / "chunk_00003.npz").write_bytes(b"garbage")                     # unreadable: recomputed
    before = (chunks / "chunk_00000.npz").stat().st_mtime_ns
    # a changed config is refused (exit 2), and nothing is touched
    p = base_dir / "tiny.toml"
    assert cli.main(["sweep", str(p), "--out", str(out), "--resume", "--chunk-size", "1",
                     "--set", "sweep.Hs=[0.0, 8.0]", "--quiet"]) == 2
    assert "cannot --resume" in capsys.readouterr().err
    assert cli.main(["sweep", str(p), "--out", str(out), "--resume", "--chunk-size", "1", "--quiet"]) == 0
    assert (chunks / "chunk_00000.npz").stat().st_mtime_ns == before         # finished chunks kept
    man = json.loads((out / "manifest.json").read_text())
    assert man["scenarios_computed_here"] == 2 and man["resumed"] is True
    resumed = read_summary(out / "summary.csv")
    pd.testing.assert_frame_equal(resumed, read_summary(full[1] / "summary.csv"), check_exact=True)


def test_diverging_scenario_is_isolated(full, base_dir):
    planted = BASE.replace('mode = ["active", "constant"]', 'mode = "constant"').replace(
        "Hs = [0.0, 6.0]", 'Hs = [0.0, 6.0, 6.0]\n"hoist.K_t" = [3.715, 3.715, 1e-3]\nzip = [["Hs", "hoist.K_t"]]')
    clean = planted.replace("[0.0, 6.0, 6.0]", "[0.0, 6.0]").replace("[3.715, 3.715, 1e-3]", "[3.715, 3.715]")
    a = S.run_sweep(cfg_of(planted), base_dir / "planted", progress=False)
    b = S.run_sweep(cfg_of(clean), base_dir / "clean", progress=False)
    assert a["status"].tolist() == ["ok", "ok", "diverged"]
    assert a.loc[2, METRICS].isna().all()
    pd.testing.assert_frame_equal(a.iloc[:2][METRICS], b[METRICS], check_exact=True)
    assert "1 diverged" in (base_dir / "planted" / "tables.md").read_text()
    # the same scenarios in the base sweep (constant rows) too: the batch never matters
    base = full[0][full[0]["mode"] == "constant"].reset_index(drop=True)
    assert np.array_equal(base[METRICS].to_numpy(), b[METRICS].to_numpy())


def test_sharded_over_two_devices_identical(full, base_dir):
    out = base_dir / "sharded"
    env = {**ENV, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    r = subprocess.run([sys.executable, "-m", "jaxtrip.cli", "sweep", str(base_dir / "tiny.toml"), "--out", str(out),
                        "--chunk-size", "2"], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "devices: 2 x cpu" in r.stderr and "chunks" in r.stderr          # the progress report
    man = json.loads((out / "manifest.json").read_text())
    assert len(man["local_devices"]) == 2
    pd.testing.assert_frame_equal(read_summary(out / "summary.csv"), read_summary(full[1] / "summary.csv"),
                                  check_exact=True)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_processes_jax_distributed(full, base_dir):
    out = base_dir / "distributed"
    port = _free_port()
    cmd = [sys.executable, "-m", "jaxtrip.cli", "sweep", str(base_dir / "tiny.toml"), "--out", str(out),
           "--chunk-size", "1", "--coordinator", f"127.0.0.1:{port}", "--num-processes", "2",
           "--wait-timeout", "400"]
    procs = [subprocess.Popen(cmd + ["--process-id", str(i)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                              text=True, env=ENV) for i in range(2)]
    outs = []
    try:
        for p in procs:
            outs.append(p.communicate(timeout=420))   # two compiles share the 2 cores
    except subprocess.TimeoutExpired:
        for p in procs:
            p.kill()
        pytest.fail("two-process sweep did not finish in 420 s")
    errs = "\n".join(e for _, e in outs)
    init_failed = ("jax.distributed" in errs or "coordination" in errs.lower()) and any(
        w in errs for w in ("DEADLINE_EXCEEDED", "UNAVAILABLE", "Failed to connect", "Address already in use"))
    if any(p.returncode != 0 for p in procs) and init_failed:
        pytest.skip("jax.distributed cannot initialise on CPU here: " + errs[-500:])
    assert all(p.returncode == 0 for p in procs), errs[-3000:]
    assert "[process 1/2]" in outs[1][1] and "process 0 writes the summary" in outs[1][1]
    man = json.loads((out / "manifest.json").read_text())
    assert man["processes"] == 2 and man["scenarios_computed_here"] == 2
    pd.testing.assert_frame_equal(read_summary(out / "summary.csv"), read_summary(full[1] / "summary.csv"),
                                  check_exact=True)


def test_position_hold(tmp_path):
    text = BASE.replace("v_peak = 1.0", "v_peak = 0.0").replace("twin = true", "twin = false").replace(
        "Hs = [0.0, 6.0]", "Hs = [6.0]")
    df = S.run_sweep(cfg_of(text), tmp_path / "hold", progress=False)
    assert (df["status"] == "ok").all() and len(df) == 2
    for c in ("chi_1.0", "chi_1.5", "chi_2.0", "rms_hold_bar"):
        assert c in df.columns and np.isfinite(df[c]).all()
    assert ((df["chi_1.0"] > df["chi_1.5"]) & (df["chi_1.5"] >= df["chi_2.0"]) & (df["chi_1.0"] < 1)).all()
    # no constant-velocity window: dp is the range over the whole recorded run; no persistence
    assert np.allclose(df["dp_bh_bar"], df["p_max_rel_bar"] - df["p_min_rel_bar"], rtol=1e-5)
    assert "rms_persist_bar" not in df.columns          # no twin: no persistence column at all
    out = tmp_path / "hold"
    assert (out / "fig_8_1_chi_vs_gamma.png").stat().st_size > 10_000
    md = (out / "tables.md").read_text()
    assert "cf. thesis Table 8.1" in md and "chi_1.5" in md


def test_per_seed_metric_columns_never_split_a_cell():
    """The watch point's extremes and the window mean vary from seed to seed like every metric:
    they are statistics of a cell, never one of its axes (a plan's sweep of 30 seeds per cell
    had been split into a cell per seed)."""
    rng = np.random.default_rng(0)
    n = 6
    df = pd.DataFrame({"scenario": range(n), "mode": ["active"] * n, "Hs": [2.0] * 3 + [4.0] * 3,
                       "seed": [0, 1, 2] * 2, "dp_bh_bar": rng.random(n), "p_watch_min_rel_bar": rng.random(n),
                       "p_watch_max_rel_bar": rng.random(n), "p_win_mean_rel_bar": rng.random(n),
                       "status": ["ok"] * n, "flags": [""] * n})
    assert S._cell_axes(df) == ["Hs"]
    cells = S.summarise(df, kinds=[])["cells"]
    watch = cells[cells["metric"] == "p_watch_min_rel_bar"]
    assert len(watch) == 2 and watch["n"].tolist() == [3, 3]
    assert watch["mean"].tolist() == pytest.approx([df["p_watch_min_rel_bar"][:3].mean(),
                                                    df["p_watch_min_rel_bar"][3:].mean()])
    emw = pd.DataFrame({**{c: df[c] for c in df.columns[:6]}, "emw_static_sg": [1.1, 1.1, 1.2, 1.2, 1.2, 1.2],
                        "emw_min_sg": rng.random(n), "emw_max_sg": rng.random(n), "emw_min_ppg": rng.random(n),
                        "emw_max_ppg": rng.random(n), "status": ["ok"] * n, "flags": [""] * n})
    assert S._cell_axes(emw) == ["Hs"]        # the EMW columns are the cell's numbers, never its axes


def test_emw_columns_against_hand_hydrostatics(full):
    """The bottom-hole EMW columns: static from the well's hydrostatics by hand (rho_a g L_d +
    rho_bb g L_bb over 1000 g TVD), the run's lowest / highest from its p_min_rel / p_max_rel,
    and 1 sg = 8.3454 ppg; the detrended dp is there, and persistence with the twin."""
    from jaxtrip.model.params import Params

    df, out = full
    w = Params().well
    g, tvd = w.g, (w.L_d + w.L_bb) * math.cos(w.theta_d)
    static = (w.p_choke + w.rho_a * g * w.L_d + w.rho_bb * g * w.L_bb) / (1000.0 * g * tvd)
    assert df["emw_static_sg"].to_numpy() == pytest.approx(static, rel=1e-5)
    for side in ("min", "max"):
        hand = static + df[f"p_{side}_rel_bar"] * 1e5 / (1000.0 * g * tvd)
        assert df[f"emw_{side}_sg"].to_numpy() == pytest.approx(hand.to_numpy(), rel=1e-5)
        assert df[f"emw_{side}_ppg"].to_numpy() == pytest.approx(8.345404 * df[f"emw_{side}_sg"].to_numpy(), rel=1e-6)
    assert (df["emw_min_sg"] < static).all() and (df["emw_max_sg"] >= static - 1e-9).all()
    assert np.isfinite(df["dp_detrended_bar"]).all() and (df["dp_detrended_bar"] > 0).all()
    csv = read_summary(out / "summary.csv")
    assert {"dp_detrended_bar", "rms_persist_bar", "emw_min_sg", "emw_max_ppg"} <= set(csv.columns)


def test_persistence_column_only_where_the_twin_ran():
    """Without the no-wave twin the summary has no rms_persist_bar column (a NaN column in
    rows marked ok would read as computed), and tables.md says it was not computed."""
    from jaxtrip.engines.sweep.columns import _RAW
    from jaxtrip.engines.sweep.summary import _summary_frame

    for twin in (False, True):
        plan = S.plan_sweep(cfg_of(BASE.replace("twin = true", f"twin = {str(twin).lower()}")))
        n = len(plan.grid)
        values = np.ones((n, len(_RAW)))
        values[:, list(_RAW).index("diverged")] = 0.0
        values[:, list(_RAW).index("t2")] = 5.0
        values[:, list(_RAW).index("p_static")] = 1.7e7
        df = _summary_frame(plan, values, list(_RAW))
        assert ("rms_persist_bar" in df.columns) is twin and (df["status"] != "diverged").all()
        md = S.tables_markdown(S.summarise(df, []), df)
        assert ("rms persistence (8.4) not computed" in md) is (not twin)


def test_gains_report_on_synthetic_data(tmp_path):
    """The gains report: per condition the best and worst (zeta, omega_b) by mean delta p,
    their spread, and the thesis design minus the best paired over the same seeds (a common
    per-seed offset cancels: the paired interval is that of the differences alone)."""
    rng = np.random.default_rng(3)
    rows = []
    for depth, scale in ((1600.0, 0.01), (3000.0, 0.5)):
        for z in (0.5, 1.0, 2.0):
            for w in (2.0, 8.0):
                for seed in range(6):
                    sea = 10.0 * seed                      # the seed's own sea, shared by every design
                    dp = 1.0 + sea + scale * ((z - 2.0) ** 2 + (w - 2.0) / 6.0) + 0.001 * rng.standard_normal()
                    rows.append({"mode": "active", "well.L_d": depth, "zeta": z, "omega_b": w, "seed": seed,
                                 "dp_bh_bar": dp, "status": "ok", "flags": ""})
    df = pd.DataFrame(rows)
    t = S.summarise(df, ["gains"])
    g = t["gains"].set_index("well.L_d")
    assert list(g.index) == [1600.0, 3000.0]
    assert list(g["best_zeta"]) == [2.0, 2.0] and list(g["best_omega_b"]) == [2.0, 2.0]
    assert list(g["worst_zeta"]) == [0.5, 0.5] and list(g["worst_omega_b"]) == [8.0, 8.0]
    assert g.loc[3000.0, "spread_bar"] == pytest.approx(0.5 * (2.25 + 1.0), abs=0.01)
    assert g.loc[1600.0, "spread_bar"] == pytest.approx(0.01 * 3.25, abs=0.005)
    assert g.loc[3000.0, "thesis_minus_best_bar"] == pytest.approx(0.5 * (1.0 + 1.0), abs=0.005)
    # paired: the seeds' spread of 50 bar cancels, so the interval is about the noise's
    assert g.loc[3000.0, "thesis_minus_best_ci95_bar"] < 0.01 and g.loc[3000.0, "n_seeds"] == 6
    md = S.tables_markdown(t, df, "gains")
    assert "## Where the gains matter" in md and "| well.L_d [m] |" in md
    paths = S.write_figures(df, tmp_path, ["gains"])
    assert [p.name for p in paths] == ["fig_gains_dp.png"] and paths[0].stat().st_size > 10_000
