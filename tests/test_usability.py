"""Issue 14 [Usability] and issue 12 "Bad input": every bad input is refused before compute with
one line naming the key (exit 2, no traceback), and output folders are never half-written.

* a trip whose ``sim.duration`` does not cover its reference (connections included);
* categorical values (``trip.direction``, mode names) exactly one of their values;
* geometry that does not fit (BHA longer than the string, pipe or BHA wider than the hole,
  areas <= 0), also on a sweep axis;
* input files (``waves.rao_file``, the scatter diagram) read at config time;
* an ``--out`` that cannot be created; ``jaxtrip check`` validating the reserved tables;
* output folders built in a temporary sibling and swapped in; ``--force`` to replace a result;
* the README / help examples that must work (``--set seeds=5``, the configs they name), LICENSE.

No test compiles or runs a simulation (the sweep-folder tests feed saved chunk files).
"""
from __future__ import annotations

import dataclasses
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from jaxtrip import cli
from jaxtrip import io as jio
from jaxtrip.config import ConfigError
from engine_configs import config_from_dict, load_config

ROOT = Path(__file__).resolve().parents[1]
CH7 = ROOT / "sweeps" / "ch7_active.toml"
ENV = {**os.environ, "JAX_PLATFORMS": "cpu"}


@pytest.fixture(autouse=True)
def _keep_xla_flags(monkeypatch):
    """cli.main kept from changing XLA_FLAGS for later tests of this process."""
    monkeypatch.setenv("XLA_FLAGS", os.environ.get("XLA_FLAGS", ""))
    monkeypatch.setattr(cli, "use_host_cores", lambda n=None: 0)


def main(argv) -> int:
    """``jaxtrip ARGV`` in this process (paths allowed in ARGV)."""
    return cli.main([str(a) for a in argv])


def one_line_error(capsys, argv, *starts: str) -> str:
    """Run the CLI, assert exit 2 and a single 'error: ...' line on stderr (no traceback)."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ") and "Traceback" not in err, err
    for s in starts:
        assert s in err, err
    return err.strip()


def cfg_err(d, overrides=()) -> str:
    with pytest.raises(ConfigError) as ei:
        config_from_dict(d, name="t", overrides=list(overrides))
    msg = str(ei.value)
    assert "\n" not in msg
    return msg


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


TINY_SWEEP = """\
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


# ----------------------------------------------------------------------------------------------
# 1. a run shorter than the trip

def _trip_end(trip) -> float:
    from jaxtrip.model.reference import make_reference, trip_duration

    ref = make_reference(trip)
    return float(ref.t0) + float(trip_duration(ref, int(trip.n_stands), trip.t_connection))


def test_duration_shorter_than_the_trip_is_refused(capsys, tmp_path):
    """The reported case: `simulate <trip> --set duration=5` ran and reported dp = -2e25, `ok`."""
    end = _trip_end(load_config(CH7, check=False).params.trip)          # 2 s + 44 s
    out = tmp_path / "o"
    err = one_line_error(capsys, ["simulate", CH7, "--set", "duration=5", "--out", out],
                         "'sim.duration' = 5.0", f"the minimum duration is {end:.6g} s")
    assert "shorter than the trip" in err and not out.exists()
    one_line_error(capsys, ["simulate", CH7, "--set", "duration=20", "--out", out], "'sim.duration' = 20.0")
    one_line_error(capsys, ["check", CH7, "--set", "duration=20"], "'sim.duration' = 20.0")
    assert main(["check", CH7, "--set", f"duration={np.ceil(end):g}", "-q"]) == 0


def test_duration_counts_every_stand_and_connection():
    from jaxtrip.model.params import Params

    d = {"duration": 150.0, "trip": {"n_stands": 2, "t_connection": 40.0, "stand_length": 30.0}}
    trip = dataclasses.replace(Params().trip, n_stands=2, t_connection=40.0, stand_length=30.0)
    end = _trip_end(trip)                                                # 2 + 2 (44 + 40) = 170 s
    msg = cfg_err(d)
    assert msg.startswith("'sim.duration' = 150.0: shorter than the trip") and "2 stands" in msg
    assert f"the minimum duration is {end:.6g} s" in msg and "trip.t_connection = 40.0 s" in msg
    config_from_dict({**d, "duration": float(np.ceil(end))})
    # a position hold needs a non-empty window after t_start
    assert cfg_err({"v_peak": 0.0, "duration": 2.0}).startswith("'sim.duration' = 2.0: too short for the position hold")


def test_a_default_duration_too_short_is_sized_up_with_a_note(capsys, tmp_path):
    """A 30 m stand at 0.5 m/s does not fit the default 50 s: the run is sized to the trip's
    end plus 5 s with one note; a duration the config sets is never changed."""
    from jaxtrip.config import GeometryWarning

    d = {"v_peak": 0.5, "trip": {"stand_length": 30.0}}
    with pytest.warns(GeometryWarning, match=r"^'sim.duration' = 50: the default is shorter than this trip; "
                                             r"sized up to \d+ s"):
        cfg = config_from_dict(d)
    end = _trip_end(cfg.params.trip)
    assert end > 50.0 and float(cfg.params.sim.duration) == np.ceil(end + 5.0)
    assert cfg_err({**d, "duration": 50.0}).startswith("'sim.duration' = 50.0: shorter than the trip")
    p = tmp_path / "slow.toml"
    p.write_text("v_peak = 0.5\n[trip]\nstand_length = 30.0\n")
    assert main(["check", str(p)]) == 0
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("jaxtrip: warning: 'sim.duration' = 50: the default is shorter")


def test_sweep_scenarios_always_cover_their_trip():
    """A sweep sets each group's duration from its longest trip (an explicit sim.duration only
    raises it), so every scenario passes the check even with a far too short duration."""
    from jaxtrip.config import model_checks as runs
    from jaxtrip.engines import sweep as S
    from jaxtrip.config import set_params

    cfg = config_from_dict(tomllib.loads(TINY_SWEEP.replace("duration = 20.0", "duration = 5.0")), name="s",
                           overrides=["sweep.v_peak=[0.5, 1.0]", "trip.n_stands=2", "trip.t_connection=3.0"])
    plan = S.plan_sweep(cfg)
    for grp in plan.groups:
        worst = set_params(grp.params, {"trip.v_peak": float(plan.grid["v_peak"].iloc[grp.rows].min())})
        assert grp.duration >= runs.trip_end(worst)
        runs.check_trip_duration(cfg.replace(params=worst), always=True)   # the slowest scenario fits
    # simulate runs sim.duration as given, so it checks even a config with a [sweep] table
    with pytest.raises(ConfigError, match=r"^'sim\.duration' = 5\.0: shorter than the trip"):
        runs.check_trip_duration(cfg, always=True)


def test_simulate_subprocess_no_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "jaxtrip.cli", "simulate", str(CH7), "--set", "duration=5",
                        "--out", str(tmp_path / "o")], capture_output=True, text=True, timeout=300, env=ENV)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.count("\n") == 1 and r.stderr.startswith("error: 'sim.duration' = 5.0: ")
    assert not (tmp_path / "o").exists() and list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------------------------
# 2. categorical values

def test_direction_must_be_exactly_plus_or_minus_one(capsys):
    assert cfg_err({"trip": {"direction": 0.5}}) == \
        "'trip.direction' = 0.5: must be exactly +1 or -1 (+1 trip out, up; -1 trip in, down)"
    assert cfg_err({"trip": {"direction": 0.0}}).startswith("'trip.direction' = 0.0: must be exactly +1 or -1")
    assert float(config_from_dict({"trip": {"direction": -1}}).params.trip.direction) == -1.0
    one_line_error(capsys, ["check", CH7, "--set", "trip.direction=0.5"], "'trip.direction' = 0.5")
    # on a sweep axis: each scenario is validated, the message names the scenario
    with pytest.raises(ConfigError, match=r"^'trip\.direction' = 0\.5: must be exactly .*sweep scenario"):
        from jaxtrip.engines.sweep import plan_sweep
        plan_sweep(config_from_dict(tomllib.loads(TINY_SWEEP), overrides=['sweep.trip.direction=[1.0, 0.5]']))


@pytest.mark.parametrize("argv, start", [
    (["--set", "mode=Active"], "error: 'mode' = \"Active\": unknown mode; expected one of"),
    (["--set", 'sweep.mode=["active", "passive"]'], "error: 'sweep.mode' = \"passive\": unknown mode"),
])
def test_mode_names_must_be_one_of_modes(capsys, tmp_path, argv, start):
    p = write(tmp_path / "s.toml", TINY_SWEEP)
    err = one_line_error(capsys, ["check", p, *argv])
    assert err.startswith(start)


# ----------------------------------------------------------------------------------------------
# 3. geometry that does not fit (issue 12, "Bad input")

@pytest.mark.parametrize("d, start", [
    ({"well": {"L_bha": 1600.0}}, "'well.L_bha' = 1600.0: must be shorter than the string"),
    ({"well": {"L_bha": 2000.0}}, "'well.L_bha' = 2000.0: must be shorter than the string"),
    ({"well": {"A_w": 0.013}}, "'well.A_w' = 0.013: must exceed the pipe outer area"),
    ({"well": {"m_bha": 40000.0}}, "'well.A_w' = 0.0366: must exceed the BHA outer area A_d + m_bha/(rho_p L_bha) = 0.06068 m^2"),
    ({"well": {"A_d": -0.01}}, "'well.A_d' = -0.01: must be > 0 m^2"),
    ({"well": {"A_w": 0.0}}, "'well.A_w' = 0.0: must be > 0 m^2"),
])
def test_geometry_that_does_not_fit(d, start):
    assert cfg_err(d).startswith(start)


def test_geometry_on_a_sweep_axis(capsys, tmp_path):
    p = write(tmp_path / "s.toml", TINY_SWEEP)
    err = one_line_error(capsys, ["sweep", p, "--dry-run", "--set", "sweep.well.m_bha=[12000.0, 40000.0]"],
                         "'well.A_w' = 0.0366: must exceed the BHA outer area")
    assert "sweep scenario" in err and "well.m_bha = 40000.0" in err


# ----------------------------------------------------------------------------------------------
# 4. input files read and validated at config time

@pytest.mark.parametrize("content, words", [
    (b"garbage\x00\xff\xfe\n", "cannot be read"),                                   # binary
    (b"period_s,amplitude\n5,0.1\nx,y\n", "line 3: non-numeric value"),              # malformed
    (b"period_s,amplitude\n5,0.1\n", "needs at least 2 data rows"),
    (b"", "no header line"),
    (None, "file not found"),                                                        # missing
])
def test_bad_rao_file_fails_at_config_time(capsys, tmp_path, content, words):
    """The reported case: a corrupt waves.rao_file passed check and --dry-run, then failed
    inside tracing with a 40-60-line traceback and exit 1."""
    rao = tmp_path / "rao.csv"
    if content is not None:
        rao.write_bytes(content)
    for argv in (["check", CH7], ["simulate", CH7, "--out", tmp_path / "o"],
                 ["sweep", write(tmp_path / "s.toml", TINY_SWEEP), "--dry-run"]):
        one_line_error(capsys, [*argv, "--set", f"waves.rao_file={rao}"], "'waves.rao_file' = ", str(rao), words)
    assert not (tmp_path / "o").exists()


def test_rao_file_that_is_a_folder(tmp_path):
    assert cfg_err({"waves": {"rao_file": str(tmp_path)}}).endswith("is a folder, not a CSV file")


def test_good_rao_file_passes(tmp_path):
    rao = write(tmp_path / "rao.csv", "# my rig\nperiod_s,heave_amp_m_per_m\n5,0.05\n10,0.3\n20,0.9\n")
    assert config_from_dict({"waves": {"rao_file": str(rao)}}).params.waves.rao_file == str(rao)


def test_bad_scatter_file_fails_in_check(capsys, tmp_path):
    bad = tmp_path / "scatter.csv"
    bad.write_bytes(b"Hs_m,Tz_s,occurrences\n1,5,x\n")
    op = ROOT / "sweeps" / "operability.toml"
    one_line_error(capsys, ["check", op, "--set", f"operability.scatter={bad}"],
                   "'operability.scatter' = ", str(bad), "not a number")
    one_line_error(capsys, ["operability", op, "--dry-run", "--set", f"operability.scatter={tmp_path / 'no.csv'}"],
                   "'operability.scatter' = ", "not found")


# ----------------------------------------------------------------------------------------------
# 5. --out that cannot be created

def test_out_under_a_file_or_a_file(capsys, tmp_path):
    f = write(tmp_path / "afile", "x")
    one_line_error(capsys, ["simulate", CH7, "--out", f / "sub"], "'--out' = ", f"{f} is a file, not a folder")
    one_line_error(capsys, ["simulate", CH7, "--out", f], "exists and is a file, not a folder")
    sweep_cfg = write(tmp_path / "s.toml", TINY_SWEEP)
    one_line_error(capsys, ["sweep", sweep_cfg, "--out", f / "sub"], f"{f} is a file")
    one_line_error(capsys, ["sweep", sweep_cfg, "--dry-run", "--out", f / "sub"], f"{f} is a file")


def test_out_in_a_read_only_place(capsys, tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    os.chmod(ro, 0o555)
    try:
        if os.access(ro, os.W_OK):   # root writes anyway: try a read-only kernel file system instead
            ro = Path("/sys")
            try:
                os.rmdir(__import__("tempfile").mkdtemp(dir=ro))
                pytest.skip("no read-only place to test (running as root, /sys writable)")
            except OSError:
                pass
        one_line_error(capsys, ["simulate", CH7, "--out", ro / "sub" / "o"], "'--out' = ",
                       "cannot create the output folder: cannot write in")
    finally:
        os.chmod(tmp_path / "ro", 0o755)


def test_out_folder_with_foreign_files_is_not_replaced(capsys, tmp_path):
    d = tmp_path / "mine"
    d.mkdir()
    write(d / "thesis.docx", "precious")
    one_line_error(capsys, ["simulate", CH7, "--out", d, "--force"], "not a jaxtrip result folder")
    assert (d / "thesis.docx").read_text() == "precious"


def test_out_check_unit(tmp_path):
    assert jio.check_out_dir(tmp_path / "a" / "b") == tmp_path / "a" / "b"
    assert not (tmp_path / "a").exists()                     # the probe leaves nothing behind
    assert list(tmp_path.iterdir()) == []


# ----------------------------------------------------------------------------------------------
# 6. jaxtrip check validates [sweep], [tune] and [operability] with their commands' messages

@pytest.mark.parametrize("config, sets, start", [
    ("table_8_2.toml", ["sweep.Hs=[-1.0]"], "error: 'sweep.Hs' = -1.0: must be >= 0 m"),
    ("table_8_2.toml", ["sweep.Hs_max=3"], "error: unknown key 'sweep.Hs_max'"),
    ("tune.toml", ["tune.learning_rat=0.1"], "error: unknown key 'tune.learning_rat'"),
    ("operability.toml", ["operability.epsilon=1.5"], "error: 'operability.epsilon' = 1.5: must lie strictly"),
    ("operability.toml", ["operability.seeds=0"], "error: 'operability.seeds' = 0: must be an integer >= 1"),
])
def test_check_validates_reserved_tables(capsys, config, sets, start):
    p = ROOT / "sweeps" / config
    argv = [x for s in sets for x in ("--set", s)]
    cmd = {"table_8_2.toml": ["sweep", p, "--dry-run"], "tune.toml": ["tune", p, "--out", "/nonexistent_jt/x"],
           "operability.toml": ["operability", p, "--dry-run"]}[config]
    err = one_line_error(capsys, ["check", p, *argv])
    assert err.startswith(start)
    assert one_line_error(capsys, [*cmd, *argv]) == err      # the same message as the command gives


def test_check_reports_the_tables(capsys):
    assert main(["check", ROOT / "sweeps" / "table_8_2.toml"]) == 0
    assert "[sweep]: 36 scenarios" in capsys.readouterr().out


# ----------------------------------------------------------------------------------------------
# 7. output folders: staged, swapped in on success, never half-written; --force

def test_staged_dir_swaps_on_success_and_keeps_the_old_folder_on_failure(tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    write(out / "summary.csv", "old")
    write(out / "stale.png", "old figure")
    (out / "chunks").mkdir()
    write(out / "chunks" / "chunk_00000.npz", "chunk")
    with pytest.raises(RuntimeError):
        with jio.staged_dir(out, keep=("chunks",)) as tmp:
            write(tmp / "summary.csv", "new, half")
            raise RuntimeError("boom")
    assert sorted(p.name for p in out.iterdir()) == ["chunks", "stale.png", "summary.csv"]
    assert (out / "summary.csv").read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]                # no sibling left
    with jio.staged_dir(out, keep=("chunks",)) as tmp:
        assert tmp.parent == out.parent and tmp.name.startswith(".res.tmp-")
        write(tmp / "summary.csv", "new")
    assert sorted(p.name for p in out.iterdir()) == ["chunks", "summary.csv"]    # stale files gone
    assert (out / "summary.csv").read_text() == "new" and (out / "chunks" / "chunk_00000.npz").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]
    # a failure under folders that did not exist removes the parents it made too
    with pytest.raises(RuntimeError):
        with jio.staged_dir(tmp_path / "x" / "y" / "res"):
            raise RuntimeError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["res"]


@pytest.fixture
def fake_runs(monkeypatch):
    """jaxtrip.engines.runs.run_simulation replaced: writes a trace, or raises when told to."""
    from jaxtrip.engines import runs

    calls = {"fail": False, "dirs": []}

    def run_simulation(cfg, out_dir):
        calls["dirs"].append(Path(out_dir))
        write(Path(out_dir) / "trace.csv", "t_s\n0\n")
        if calls["fail"]:
            raise RuntimeError("the model failed")
        jio.write_manifest(Path(out_dir) / "manifest.json", {"run": cfg.name, "kind": cfg.kind})
        return {"trace": str(Path(out_dir) / "trace.csv")}

    monkeypatch.setattr(runs, "run_simulation", run_simulation)
    return calls


def test_failed_simulate_leaves_nothing_behind(tmp_path, fake_runs):
    """The reported case: a failed simulate left a lone config.resolved.toml."""
    fake_runs["fail"] = True
    out = tmp_path / "new" / "run"
    with pytest.raises(RuntimeError, match="the model failed"):
        main(["simulate", str(CH7), "--out", str(out)])
    assert list(tmp_path.iterdir()) == []


def test_finished_result_needs_force(capsys, tmp_path, fake_runs):
    out = tmp_path / "run"
    assert main(["simulate", str(CH7), "--out", str(out), "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["config.resolved.toml", "manifest.json", "trace.csv"]
    before = (out / "manifest.json").read_text()
    err = one_line_error(capsys, ["simulate", CH7, "--out", out], f"'--out' = \"{out}\": already holds a finished "
                         "trip 'ch7_active' (", "add --force to replace it")
    assert "--resume" not in err and (out / "manifest.json").read_text() == before
    # a failed --force rerun leaves the finished result exactly as it was
    fake_runs["fail"] = True
    with pytest.raises(RuntimeError):
        main(["simulate", str(CH7), "--out", str(out), "--force", "-q"])
    assert (out / "manifest.json").read_text() == before and sorted(p.name for p in tmp_path.iterdir()) == ["run"]
    fake_runs["fail"] = False
    write(out / "stale.txt", "from an older run")
    assert main(["simulate", str(CH7), "--out", str(out), "--force", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["config.resolved.toml", "manifest.json", "trace.csv"]


def _fabricate_chunks(cfg, out: Path):
    """Chunk files of ``cfg``'s sweep as an interrupted run would leave them (made-up finite
    values), so that run_sweep(resume=True) computes nothing."""
    from jaxtrip.engines import sweep as S

    plan = S.plan_sweep(cfg)
    names = S._output_names(plan.chi_gammas)
    rng = np.random.default_rng(0)
    for k, (_, rows) in enumerate(plan.chunks):
        vals = rng.uniform(1.0, 2.0, size=(len(rows), len(names)))
        vals[:, names.index("diverged")] = 0.0
        S._write_chunk(out / "chunks" / f"chunk_{k:05d}.npz", k, rows, vals, names, plan.fingerprint)
    jio.atomic_write_json(out / "chunks" / "fingerprint.json", {"fingerprint": plan.fingerprint})
    return plan


def test_sweep_result_files_are_swapped_in_together(capsys, tmp_path, monkeypatch):
    """The reported case: a failed rerun into a sweep folder rewrote config.resolved.toml but
    left the old summary, tables and manifest."""
    from jaxtrip.engines import sweep as S

    p = write(tmp_path / "tiny.toml", TINY_SWEEP)
    cfg = load_config(p)
    out = tmp_path / "sw"
    _fabricate_chunks(cfg, out)
    S.run_sweep(cfg, out, resume=True, progress=False)                   # collects, computes nothing
    files = sorted(x.name for x in out.iterdir())
    assert {"summary.csv", "tables.md", "manifest.json", "config.resolved.toml", "chunks"} <= set(files)
    snapshot = {f: (out / f).read_bytes() for f in files if f != "chunks"}
    assert sorted(x.name for x in tmp_path.iterdir()) == ["sw", "tiny.toml"]
    # a finished sweep is refused without --force / --resume, before compute; --dry-run only notes it
    one_line_error(capsys, ["sweep", p, "--out", out], "already holds a finished sweep 'tiny' (4 scenarios",
                   "add --force to replace it or --resume to reuse its finished chunks")
    assert main(["sweep", str(p), "--out", str(out), "--dry-run"]) == 0
    assert "a real run needs --force or --resume" in capsys.readouterr().err
    # a rerun that fails while writing its results leaves the old result files untouched
    from jaxtrip.engines.sweep import tables as sweep_tables

    monkeypatch.setattr(sweep_tables, "tables_markdown", lambda *a, **k: (_ for _ in ()).throw(RuntimeError("disk full")))
    with pytest.raises(RuntimeError, match="disk full"):
        S.run_sweep(load_config(p, ["run.title=changed"]), out, resume=True, progress=False)
    assert {f: (out / f).read_bytes() for f in snapshot} == snapshot
    assert sorted(x.name for x in out.iterdir()) == files and len(list((out / "chunks").glob("chunk_*.npz"))) == 1
    assert sorted(x.name for x in tmp_path.iterdir()) == ["sw", "tiny.toml"]


def test_tune_is_staged(tmp_path, monkeypatch):
    from jaxtrip.engines import tuning as T

    out = tmp_path / "tuning"
    out.mkdir()
    write(out / "tuned.json", "{}")
    write(out / "manifest.json", "{}")

    def fail(cfg, stage, **kw):
        write(stage / "tuned.json", "half")
        raise RuntimeError("diverged")

    from jaxtrip.engines.tuning import run as tuning_run
    monkeypatch.setattr(tuning_run, "_run_tuning", fail)
    with pytest.raises(RuntimeError):
        T.run_tuning(None, out)
    assert (out / "tuned.json").read_text() == "{}" and sorted(x.name for x in tmp_path.iterdir()) == ["tuning"]
    monkeypatch.setattr(tuning_run, "_run_tuning", lambda cfg, stage, **kw: write(stage / "tuned.json", "new") and {})
    T.run_tuning(None, out)
    assert sorted(x.name for x in out.iterdir()) == ["tuned.json"] and (out / "tuned.json").read_text() == "new"


def test_tune_and_operability_refuse_a_finished_result(capsys, tmp_path):
    out = tmp_path / "res"
    out.mkdir()
    jio.write_manifest(out / "manifest.json", {"run": "x", "kind": "tune"})
    one_line_error(capsys, ["tune", ROOT / "sweeps" / "tune.toml", "--out", out], "already holds a finished tune 'x'",
                   "add --force")
    op = ROOT / "sweeps" / "operability.toml"
    small = ["--set", "operability.Hs=[2.0]", "--set", "operability.Tp=[8.0]", "--set", "operability.speeds=[0.5]"]
    one_line_error(capsys, ["operability", op, "--out", out, *small], "already holds a finished tune 'x'",
                   "--force to replace it or --resume")


# ----------------------------------------------------------------------------------------------
# 8. documentation: examples that work, LICENSE

def test_readme_seeds_example_works():
    readme = (ROOT / "docs" / "engines" / "sweep.md").read_text()
    assert "jaxtrip sweep sweeps/modes.toml --set seeds=5 --out /tmp/modes" in readme
    cfg = load_config(ROOT / "sweeps" / "modes.toml", ["seeds=5"])
    assert cfg.table("sweep")["seeds"] == 5 and cfg.raw["sweep"]["seeds"] == 5
    assert load_config(ROOT / "sweeps" / "operability.toml", ["seeds=7"], check=False).table("operability")["seeds"] == 7
    assert load_config(ROOT / "sweeps" / "table_8_2.toml", ["Hs=[2.0, 4.0]"]).table("sweep")["Hs"] == [2.0, 4.0]
    assert float(load_config(ROOT / "sweeps" / "table_8_2.toml", ["Hs=4"]).params.waves.Hs) == 4.0   # scalar: base
    assert cfg_err({}, ["seeds=5"]).startswith("'seeds' = 5: is an option of a [sweep], [tune], [operability], [design] or [plan] table")


def test_help_and_readme_name_configs_that_exist(capsys):
    for sub in ("simulate", "check", "sweep", "tune", "operability", "plan"):
        with pytest.raises(SystemExit):
            main([sub, "--help"])
        text = capsys.readouterr().out
        for name in re.findall(r"sweeps/[A-Za-z0-9_]+\.toml", text):
            assert (ROOT / name).is_file(), (sub, name)
        if sub != "check":
            assert "--force" in text
    table = (ROOT / "docs" / "results.md").read_text().split("# Committed runs and results")[1].split("\n## ")[0]
    cmds = re.findall(r"`(jaxtrip (?:simulate|sweep|tune|design|operability|plan) (sweeps/\S+\.toml).*?)`", table)
    # every committed result folder has its row, and every row's folder is committed
    outs = {o for o in re.findall(r"\| `results/([^`/]+)/` \|", table)}
    assert outs == {p.name for p in (ROOT / "results").iterdir() if p.is_dir() and not p.name.startswith(".")}
    assert len(cmds) == len(outs) - 1            # mpd_connection: its config names its three commands
    for cmd, path in cmds:
        assert cmd.endswith(" --force") and (ROOT / path).is_file()


def test_the_main_job_leaves_the_tracked_files_as_committed():
    """The README's first command writes into an ignored folder, and no committed result is a
    file that a run without the parquet extra would not write again (summary.parquet)."""
    first = (ROOT / "README.md").read_text().split("```bash\n", 1)[1].splitlines()[0]
    out = first.split("--out ", 1)[1].split()[0]
    assert first.endswith(f"jaxtrip sweep sweeps/table_8_2.toml --out {out}") and not out.startswith("results")
    git = ["git", "-C", str(ROOT)]
    if subprocess.run([*git, "rev-parse"], capture_output=True).returncode != 0:
        pytest.skip("not a git checkout")
    for path in (f"{out}/summary.csv", "results/x/summary.parquet"):
        assert subprocess.run([*git, "check-ignore", "-q", path], capture_output=True).returncode == 0, path
    tracked = subprocess.run([*git, "ls-files", "results"], capture_output=True, text=True, check=True).stdout
    assert tracked and not [f for f in tracked.splitlines() if f.endswith(".parquet")]


def test_license_matches_pyproject():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "Copyright (c) 2026 the jaxtrip developers" in text
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"] == {"text": "MIT"}
