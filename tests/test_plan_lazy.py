"""A sweep's plan without its grid (:mod:`jaxtrip.engines.sweep`): counting, grouping, chunking and
validating cost the number of axis values, not of scenarios; the grid, the chunks' scenario
indices and the fingerprint are those of the materialised plan of earlier versions (so an
existing run's fingerprint is unchanged); the dry run's estimates; the scenario cap.

Nothing here compiles a simulation (the dry runs of 10^8 seeds run in subprocesses to measure
their wall time and peak memory).
"""
from __future__ import annotations

import dataclasses
import glob
import hashlib
import importlib
import json
import math
import os
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from jaxtrip import cli
from jaxtrip import io as jio
from jaxtrip.config import get_param, resolved_toml, set_params
from engine_configs import config_from_dict, load_config
S = importlib.import_module("jaxtrip.engines.sweep")   # the module (jaxtrip.engines.sweep is also the API's function)

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "JAX_PLATFORMS": "cpu"}
TINY = """\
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
lanes = 2
duration_margin = 2.0
"""
VARIANTS = [
    [], ["sweep.seeds=7", "sweep.chunk_size=3"], ["sweep.sim.n_cells=[16, 8, 16]"],
    ['sweep.sim.dtype=["float32", "float64"]', "sweep.seeds=[3, 9, 1]", "sweep.sim.n_cells=[16, 8]",
     "sweep.v_peak=[0.5, 1.0]"],
    ['sweep.mode="constant_cmc"'], ["sweep.well.tau_0=[5.0, 7]", "sweep.Tp=[10, 12.5]", 'sweep.zip=[["Hs", "Tp"]]'],
    ["sweep.sim.n_cells=[16, 8]", "sweep.Tp=[10, 11]", 'sweep.zip=[["sim.n_cells", "Tp"]]', "sweep.seeds=5",
     "sweep.chunk_size=4"],
    ["sweep.v_peak=[0.0, 1.0]"], ["sweep.trip.t_connection=[0.0, 3.0]", "trip.n_stands=2"],
]


@pytest.fixture(autouse=True)
def _keep_xla_flags(monkeypatch):
    """cli.main may split the CPU into host devices through XLA_FLAGS; keep that from leaking."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr(cli, "use_host_cores", lambda n=None: 0)


def tiny(overrides=()):
    return config_from_dict(tomllib.loads(TINY), name="tiny", overrides=list(overrides))


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


# ----------------------------------------------------------------------------------------------
# the materialised plan of earlier versions, as the reference

def _old_grid(cfg):
    """The grid as earlier versions built it: one dict per scenario, then a DataFrame."""
    axes, zips, seeds, _ = S._parse_sweep(cfg)
    by_col = {a.column: a for a in axes}
    zip_of = {c: i for i, g in enumerate(zips) for c in g}
    factors, done = [], set()
    for a in axes:
        if a.column in zip_of:
            gi = zip_of[a.column]
            if gi in done:
                continue
            done.add(gi)
            cols = zips[gi]
            factors.append([{c: by_col[c].values[i] for c in cols} for i in range(len(by_col[cols[0]].values))])
        else:
            factors.append([{a.column: v} for v in a.values])
    factors.append([{"seed": s} for s in seeds])
    base = cfg.params
    const = {"mode": S._mode_name(float(np.asarray(base.control.active)), float(np.asarray(base.control.cmc_free)))}
    for col, key in S.NAMED_AXES.items():
        if key:
            const[col] = float(get_param(base, key))
    rows = []
    import itertools
    for combo in itertools.product(*factors):
        r = dict(const)
        for d in combo:
            r.update(d)
        rows.append(r)
    cols = [c for c in S.SUMMARY_COLUMNS if c != "scenario"] + [a.column for a in axes if a.column not in S.NAMED_AXES]
    df = pd.DataFrame(rows, columns=cols)
    df.index = pd.RangeIndex(len(df), name="scenario")
    return df, axes


def _old_groups(cfg, grid, axes, margin):
    """(statics, rows, duration) per group as earlier versions computed them, over every row."""
    from jaxtrip.model.reference import make_reference, trip_duration

    static_axes = [a for a in axes if a.key is not None and S._is_static(a.key)]
    order: dict = {}
    for i in range(len(grid)):
        order.setdefault(tuple(grid[a.column].iloc[i] for a in static_axes), []).append(i)
    out = []
    for s, rows in order.items():
        statics = {a.key: (v.item() if hasattr(v, "item") else v) for a, v in zip(static_axes, s)}
        p = set_params(cfg.params, statics, check=False)
        sub = grid.iloc[rows]
        vals = {}
        for f in ("v_peak", "a_peak", "stand_length", "t_start", "direction"):
            col = S._COLUMN_OF.get(f"trip.{f}", f"trip.{f}")
            vals[f] = np.asarray(sub[col], float) if col in sub.columns else np.full(len(sub), float(getattr(p.trip, f)))
        ref = make_reference(dataclasses.replace(p.trip, **vals))
        col = "trip.t_connection"
        t_conn = np.asarray(sub[col], float) if col in sub.columns else float(p.trip.t_connection)
        t3 = float(np.max(np.asarray(ref.t0) + np.asarray(trip_duration(ref, int(p.trip.n_stands), t_conn))))
        dur = float(math.ceil(t3 + margin - 1e-9))
        if S._explicit(cfg, "sim.duration") or "sim.duration" in statics:
            dur = max(dur, float(p.sim.duration))
        out.append((statics, np.asarray(rows, np.int64), dur, set_params(p, {"sim.duration": dur}, check=False)))
    return out


def _old_fingerprint(plan, grid, groups) -> str:
    from jaxtrip import __version__
    from jaxtrip.config import params_to_dict

    doc = {
        "jaxtrip": __version__,
        "grid": jio.to_jsonable({c: grid[c].tolist() for c in grid.columns}),
        "axes": [(a.column, a.key) for a in plan.axes],
        "groups": [{"params": params_to_dict(p), "rows": rows.tolist()} for _, rows, _, p in groups],
        "twin": plan.twin, "chi_gammas": list(plan.chi_gammas), "chunk_size": plan.chunk_size,
        "lanes": plan.lanes, "outputs": list(S._RAW),
    }
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def _configs():
    out = [(f"tiny {v}", tiny(v)) for v in VARIANTS]
    for p in sorted(glob.glob(str(ROOT / "sweeps" / "*.toml"))):
        cfg = load_config(p)
        if cfg.table("sweep") is not None:
            out.append((Path(p).name, cfg))
    return out


@pytest.mark.parametrize("name, cfg", _configs(), ids=[n for n, _ in _configs()])
def test_lazy_plan_is_the_materialised_plan(name, cfg):
    """Grid, groups (statics, scenario indices, duration), chunks and fingerprint equal those
    of the plan built row by row, for static axes with repeated values, zips holding a static
    axis, seed lists and counts, string axes, and the committed configs."""
    plan = S.plan_sweep(cfg)
    grid, axes = _old_grid(cfg)
    pd.testing.assert_frame_equal(plan.grid, grid, check_exact=True)
    margin = (cfg.table("sweep") or {}).get("duration_margin", S.DEFAULT_MARGIN)
    old = _old_groups(cfg, grid, axes, margin)
    assert [(g.statics, g.duration) for g in plan.groups] == [(s, d) for s, _, d, _ in old]
    for g, (_, rows, _, _) in zip(plan.groups, old):
        assert g.n == len(rows) and np.array_equal(g.rows, rows)
    chunks = [(gi, rows[a:a + plan.chunk_size]) for gi, (_, rows, _, _) in enumerate(old)
              for a in range(0, len(rows), plan.chunk_size)]
    assert len(plan.chunks) == len(chunks)
    for k, ((gi, rows), (gj, ref)) in enumerate(zip(plan.chunks, chunks)):
        assert gi == gj and np.array_equal(rows, ref) and plan.chunks.length(k) == len(ref)
    assert plan.fingerprint == _old_fingerprint(plan, grid, old)


def test_committed_fingerprints_unchanged():
    """The committed sweep folders' chunks/fingerprint.json still match their configs' plans
    (when the model's defaults have not moved since they were computed: then the old code
    would not match either, and the check is skipped for that folder)."""
    checked = 0
    for fp_file in sorted(ROOT.glob("results/*/chunks/fingerprint.json")):
        cfg_file = ROOT / "sweeps" / f"{fp_file.parents[1].name}.toml"
        if not cfg_file.exists():
            continue
        cfg = load_config(cfg_file)
        plan = S.plan_sweep(cfg)
        if plan.fingerprint == json.loads(fp_file.read_text())["fingerprint"]:
            checked += 1
        else:
            grid, axes = _old_grid(cfg)
            old = _old_groups(cfg, grid, axes, (cfg.table("sweep") or {}).get("duration_margin", S.DEFAULT_MARGIN))
            assert plan.fingerprint == _old_fingerprint(plan, grid, old)   # the model moved, not the hash
    if not checked:
        pytest.skip("no committed fingerprint matches the current model's defaults")


def test_plan_of_1e8_seeds_in_process_builds_nothing():
    """Counting, groups, chunks, a chunk's indices and inputs for 4 x 10^8 scenarios: no grid."""
    t0 = time.perf_counter()
    plan = S.plan_sweep(tiny(["sweep.seeds=100000000", "sweep.sim.n_cells=[16, 8]"]))
    assert time.perf_counter() - t0 < 10
    assert plan.n_scenarios == 8 * 10 ** 8 and plan.n_seeds == 10 ** 8 and len(plan.groups) == 2
    assert len(plan.chunks) == 2 * math.ceil(4 * 10 ** 8 / 256)
    gi, rows = plan.chunks[-1]             # mode constant, Hs 6, n_cells 8: the last 256 seeds
    assert gi == 1 and len(rows) == 256 and np.array_equal(rows, np.arange(plan.n_scenarios - 256, plan.n_scenarios))
    assert plan._grid_df is None and plan._fp is None and all(g._rows is None for g in plan.groups)
    # a chunk's columns come from the index (seed = run.seed + the last digit), not from a grid
    assert list(plan.index.column("seed", rows[-2:])) == [5 + 10 ** 8 - 2, 5 + 10 ** 8 - 1]
    assert list(plan.index.column("mode", np.array([0, plan.n_scenarios - 1]))) == ["active", "constant"]
    assert list(plan.index.column("sim.n_cells", rows[:1])) == [8]
    X, seeds = S._chunk_inputs(plan, plan.groups[gi], rows, S._leaf_keys(plan.groups[gi].params), np.float32)
    assert X.shape[0] == 256 and seeds[-1] == 5 + 10 ** 8 - 1
    assert "800000000 scenarios (8 cells x 100000000 seeds)" in plan.describe()


def _dry_run(cfg: Path, out: Path, *sets: str) -> tuple[float, float, subprocess.CompletedProcess]:
    """(wall s, peak RSS MB, result) of ``jaxtrip sweep CFG --dry-run`` in a fresh process."""
    code = ("import resource, sys\nfrom jaxtrip.cli import main\nrc = main(sys.argv[1:])\n"
            "print('PEAK_RSS_MB', resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, file=sys.stderr)\n"
            "sys.exit(rc)\n")
    argv = ["sweep", str(cfg), "--dry-run", "--out", str(out)] + [x for s in sets for x in ("--set", s)]
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, timeout=300, env=ENV)
    wall = time.perf_counter() - t0
    peak = float(r.stderr.rsplit("PEAK_RSS_MB", 1)[1].split()[0])
    return wall, peak, r


def test_dry_run_of_1e8_seeds_takes_seconds_and_no_memory(tmp_path):
    """The reported case: --dry-run of a huge seed count materialised the grid (81 s and 8.7 GB
    at 2e6 seeds, killed at 1e8). Now it takes the time and memory of a one-seed dry run."""
    cfg = write(tmp_path / "big.toml", TINY)
    small_wall, small_mb, small = _dry_run(cfg, tmp_path / "o1", "sweep.seeds=1")
    wall, big_mb, big = _dry_run(cfg, tmp_path / "o2", "sweep.seeds=100000000")
    assert small.returncode == 0 and big.returncode == 0, big.stderr
    assert "400000000 scenarios (4 cells x 100000000 seeds) in 1562500 chunk(s)" in big.stdout
    assert "estimate:" in big.stdout and "memory:" in big.stdout and "over the cap" in big.stdout
    # the cost of a one-seed dry run (imports) plus a little: not a benchmark, a bound on laziness
    assert wall < small_wall + 15, (small_wall, wall)
    assert big_mb - small_mb < 64, (small_mb, big_mb)
    assert not (tmp_path / "o2").exists()          # a dry run writes nothing


# ----------------------------------------------------------------------------------------------
# the scenario cap

def one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err.strip()


def test_cap_refuses_before_any_compute(tmp_path, capsys, monkeypatch):
    p = write(tmp_path / "tiny.toml", TINY)
    out = tmp_path / "o"
    runs = []
    monkeypatch.setattr(S, "run_sweep", lambda cfg, out, **kw: runs.append(kw) or None)
    t0 = time.perf_counter()
    assert cli.main(["sweep", str(p), "--out", str(out), "--set", "sweep.seeds=100000000"]) == 2
    assert one_line(capsys) == (
        "error: 'sweep.max_scenarios' = 1000000: the sweep has 400000000 scenarios (4 cells x 100000000 seeds), "
        "more than this cap (the default); add --yes to run it anyway, or check its cost first with --dry-run")
    assert time.perf_counter() - t0 < 5 and not out.exists() and not runs
    # the cap from the config, from the command line; invalid caps
    assert cli.main(["sweep", str(p), "--out", str(out), "--set", "sweep.max_scenarios=3"]) == 2
    assert one_line(capsys).startswith("error: 'sweep.max_scenarios' = 3: the sweep has 4 scenarios (4 cells x 1 "
                                       "seeds), more than this cap (set in the config)")
    assert cli.main(["sweep", str(p), "--out", str(out), "--max-scenarios", "2"]) == 2
    assert one_line(capsys).startswith("error: '--max-scenarios' = 2: the sweep has 4 scenarios")
    assert cli.main(["sweep", str(p), "--out", str(out), "--max-scenarios", "0"]) == 2
    assert one_line(capsys) == "error: '--max-scenarios' = 0: must be an integer >= 1"
    assert cli.main(["sweep", str(p), "--out", str(out), "--set", "sweep.max_scenarios=0"]) == 2
    assert one_line(capsys) == "error: 'sweep.max_scenarios' = 0: must be an integer >= 1"
    assert cli.main(["sweep", str(p), "--out", str(out), "--probe"]) == 2
    assert one_line(capsys).startswith("error: '--probe' = true: measures the machine for the estimate of a --dry-run")
    for cmd in ("plan", "operability"):          # the same refusal, before the config is read
        assert cli.main([cmd, str(ROOT / "sweeps" / f"{'trip_plan' if cmd == 'plan' else cmd}.toml"), "--out",
                         str(out), "--probe"]) == 2
        assert one_line(capsys).startswith("error: '--probe' = true: measures the machine")
    assert not out.exists() and not runs
    # --yes runs it; a cap above the count too; a dry run only notes the cap
    assert cli.main(["sweep", str(p), "--out", str(out), "--max-scenarios", "2", "--yes", "-q"]) == 0
    assert cli.main(["sweep", str(p), "--out", str(out), "--max-scenarios", "4", "-q"]) == 0
    assert len(runs) == 2
    assert cli.main(["sweep", str(p), "--out", str(out), "--max-scenarios", "2", "--dry-run"]) == 0
    assert "over the cap: 4 scenarios > --max-scenarios = 2 (given); a real run is refused without --yes" \
        in capsys.readouterr().out


# ----------------------------------------------------------------------------------------------
# estimates

REF = """\
duration = 50.0
v_peak = 1.0
Hs = 6.0
Tp = 12.0
[sweep]
mode = "active"
seeds = 1024
lanes = 128
duration_margin = 0.0    # the trip ends at 46 s: every scenario runs the 50 s of the benchmark
"""


def test_estimate_from_the_benchmark_reproduces_it():
    """1024 reference scenarios (50 s + the 10 s pre-roll at dt = 1/140 s, 32 cells) at the
    committed 10,387 simulated s per wall s: 5.92 s, the benchmark's wall time."""
    plan = S.plan_sweep(config_from_dict(tomllib.loads(REF), name="ref"))
    est = S.estimate(plan)
    assert est["compute_s"] == pytest.approx(5.92, rel=0.01) and est["source"] == S.BENCH_SOURCE
    assert est["compile_s"] == S.COMPILE_S and est["process_MB"] == S.PROCESS_MB
    big = S.estimate(S.plan_sweep(config_from_dict(tomllib.loads(REF), name="ref", overrides=["sweep.seeds=10240"])))
    assert big["compute_s"] == pytest.approx(10 * est["compute_s"]) and big["table_MB"] == pytest.approx(10 * est["table_MB"])
    twin = S.estimate(S.plan_sweep(config_from_dict(tomllib.loads(REF), name="ref", overrides=["sweep.twin=true"])))
    assert twin["compute_s"] == pytest.approx(2 * est["compute_s"])
    assert twin["compile_s"] == pytest.approx(S.COMPILE_S * 2.2)    # the twin program compiles longer
    text = S.describe_estimate(est, 1)
    assert "estimate: 27 s (6 s computing + 21 s compiling 1 group(s))" in text and "--probe measures" in text


def test_estimate_uses_the_rate_of_the_earlier_run(tmp_path):
    cfg = config_from_dict(tomllib.loads(REF), name="ref")
    plan = S.plan_sweep(cfg)
    out = tmp_path / "ref"
    jio.atomic_write_json(out / "manifest.json", {
        "timestamp": "2026-12-20T10:00:00+00:00", "n_scenarios": 100, "scenarios_computed_here": 50,
        "compute_time_s": 10.0, "compile_time_s": 30.0, "twin": False, "peak_rss_MB": 2500.0,
        "groups": [{"n": 100, "duration_s": 50.0, "statics": {}}]})
    jio.atomic_write_text(out / "config.resolved.toml", resolved_toml(cfg))
    est = S.estimate(plan, out)
    # 50 scenarios x 8400 steps in 10 s -> 42,000 steps/s; 1024 x 8400 of them
    assert est["steps_per_s"] == pytest.approx(42_000) and est["compute_s"] == pytest.approx(1024 * 8400 / 42_000)
    assert est["compile_s"] == 30.0 and est["process_MB"] == 2500.0 and str(out) in est["source"]
    (out / "manifest.json").write_text("{}")            # a manifest without a measurement: the default
    assert S.estimate(plan, out)["source"] == S.BENCH_SOURCE


def test_estimate_of_several_sweeps_adds_compute_and_compiles_once_where_shared():
    """An engine of several sweeps (operability: one per speed; a trip plan: one program per
    depth group for every sweep): compute, table and chunk files add up, the process is the
    largest, compile adds up or (compile_once) is the largest sweep's."""
    a = S.plan_sweep(config_from_dict(tomllib.loads(REF), name="ref"))
    b = S.plan_sweep(config_from_dict(tomllib.loads(REF), name="ref", overrides=["sweep.seeds=2048"]))
    ea, eb = S.estimate(a), S.estimate(b)
    both = S.estimate_runs([(a, None), (b, None)])
    assert both["compute_s"] == pytest.approx(ea["compute_s"] + eb["compute_s"])
    assert both["table_MB"] == pytest.approx(ea["table_MB"] + eb["table_MB"])
    assert both["compile_s"] == pytest.approx(ea["compile_s"] + eb["compile_s"])
    assert S.estimate_runs([(a, None), (b, None)], compile_once=True)["compile_s"] == pytest.approx(eb["compile_s"])
    assert both["process_MB"] == max(ea["process_MB"], eb["process_MB"])
    with pytest.raises(ValueError):
        S.estimate_runs([])


def test_chunk_files_estimate_is_their_size(tmp_path):
    plan = S.plan_sweep(tiny(["sweep.seeds=3", "sweep.chunk_size=5"]))     # 12 scenarios: chunks of 5, 5, 2
    names = S._output_names(plan.chi_gammas)
    for k, (_, rows) in enumerate(plan.chunks):
        S._write_chunk(tmp_path / f"chunk_{k:05d}.npz", k, rows, np.zeros((len(rows), len(names))), names,
                       plan.fingerprint)
    size = sum(p.stat().st_size for p in tmp_path.glob("chunk_*.npz"))
    assert S.estimate(plan)["chunk_files_MB"] * 2 ** 20 == pytest.approx(size, abs=64)


def test_done_chunks_reads_headers_only(tmp_path, monkeypatch):
    plan = S.plan_sweep(tiny(["sweep.chunk_size=1"]))
    names = S._output_names(plan.chi_gammas)
    for k, (_, rows) in enumerate(plan.chunks):
        fp = plan.fingerprint if k != 2 else "another sweep"
        S._write_chunk(tmp_path / f"chunk_{k:05d}.npz", k, rows, np.ones((len(rows), len(names))), names, fp)
    (tmp_path / "chunk_00003.npz").write_bytes(b"garbage")
    (tmp_path / "chunk_00009.npz").write_bytes((tmp_path / "chunk_00000.npz").read_bytes())   # beyond the plan
    monkeypatch.setattr(np, "load", lambda *a, **k: (_ for _ in ()).throw(AssertionError("read a whole chunk")))
    assert S.done_chunks(plan, tmp_path) == (2, 2)


def test_probe_runs_measures_each_program_class_once_and_follows_the_run(monkeypatch):
    """--probe (:func:`probe_runs`) of two sweeps, each of two cell counts; the second is longer,
    so its programs differ from the first's by the run's length only: two program classes
    are compiled and one chunk of each computed (compile and compute stubbed with a clock:
    a chunk takes its lane batches dealt to the devices times a batch's time). Every group's
    compute is its chunks' batch rounds at its class's measured batch time, scaled by its
    steps; compile time follows the run: the first sweep loads the two programs the probe put
    in the store, the second compiles its own two (another length). Without the store every
    program compiles."""
    import jax

    from jaxtrip.engines.sweep import cost as cost_mod

    nd = len(jax.local_devices())
    clock = {"t": 0.0}
    per_round = {16: 0.4, 8: 0.1}              # wall seconds of one batch round of each class
    seen = set()

    def fake_compiled(params, twin, chi, lanes, devices, mpd=False):
        sig = cost_mod._signature(params, twin, chi, lanes, devices, mpd)
        first = sig not in seen
        seen.add(sig)
        return [None], [], [], np.float32, (10.0 if first else 1.0)

    def fake_run(plan, gi, rows, devices):
        g = plan.groups[gi]
        clock["t"] += (-(-(-(-len(rows) // plan.lanes)) // nd)) * per_round[int(g.params.sim.n_cells)]

    monkeypatch.setattr(cost_mod, "_compiled", fake_compiled)
    monkeypatch.setattr(cost_mod, "_run_chunk", fake_run)
    monkeypatch.setattr(cost_mod.time, "perf_counter", lambda: clock["t"])
    a = S.plan_sweep(tiny(["sweep.sim.n_cells=[16, 8]", "sweep.seeds=5", "sweep.chunk_size=7"]))
    b = S.plan_sweep(tiny(["sweep.sim.n_cells=[16, 8]", "sweep.seeds=5", "sweep.chunk_size=7",
                           "sweep.duration_margin=20.0"]))
    assert len(a.groups) == len(b.groups) == 2 and a.groups[0].n == 20      # chunks of 7, 7, 6
    probed_steps = {int(g.params.sim.n_cells): S._work(g.params, 1, False) for g in a.groups}
    for store, want in ((True, (2.0, 20.0)), (False, (20.0, 20.0))):
        seen.clear()
        monkeypatch.setattr("jaxtrip.cache.program_key", lambda *p, _s=store: "key" if _s else None)
        logged = []
        pa, pb = S.probe_runs([a, b], log=logged.append)
        assert len(logged) == 2 and "16 cells" in logged[0] and "8 cells" in logged[1]
        assert (pa["compile_total_s"], pb["compile_total_s"]) == pytest.approx(want)
        assert "2 program(s)" in pa["source"]
        for plan, pr in ((a, pa), (b, pb)):
            est = S.estimate(plan, None, pr)
            want_s = 0.0
            for g in plan.groups:
                n = int(g.params.sim.n_cells)
                rounds = sum(-(-(-(-r // plan.lanes)) // nd) for r in (7, 7, 6))
                want_s += rounds * per_round[n] * S._work(g.params, 1, False) / probed_steps[n]
            assert est["compute_s"] == pytest.approx(want_s, rel=1e-9) and est["compile_s"] == pr["compile_total_s"]
        assert S.estimate(b, None, pb)["compute_s"] > S.estimate(a, None, pa)["compute_s"]    # the longer run
        both = S.estimate_runs([(a, None), (b, None)], probed=[pa, pb])
        assert both["compile_s"] == pytest.approx(sum(want)) and both["source"].startswith("--probe")
