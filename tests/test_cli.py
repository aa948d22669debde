"""The command line: help texts, exit codes, config errors, simulate's contract with jaxtrip.engines.runs."""
from __future__ import annotations

import os
import subprocess
import sys
import types
from pathlib import Path

import pytest

from jaxtrip import cli
from engine_configs import load_config


@pytest.fixture
def fake_runs(monkeypatch):
    """A stand-in for jaxtrip.engines.runs (written elsewhere) recording its calls."""
    calls = []
    mod = types.ModuleType("jaxtrip.engines.runs")

    def run_simulation(cfg, out_dir):
        calls.append((cfg, Path(out_dir)))
        print("progress from the model")
        (Path(out_dir) / "trace.csv").write_text("t_s\n0\n")
        return {"trace": str(Path(out_dir) / "trace.csv")}

    mod.run_simulation = run_simulation
    monkeypatch.setitem(sys.modules, "jaxtrip.engines.runs", mod)
    return calls


@pytest.fixture
def good(tmp_path):
    p = tmp_path / "calm.toml"
    p.write_text('mode = "active_cmc"\nHs = 2.0\n[run]\nkind = "trip"\nseed = 3\n')
    return p


@pytest.fixture
def bad(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[well]\ntau0 = 5.0\n")
    return p


def test_main_help(capsys):
    with pytest.raises(SystemExit) as ei:
        cli.main(["--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    for word in ("usage: jaxtrip", "simulate", "params", "check", "results/<config name>/", "heave"):
        assert word in out


@pytest.mark.parametrize("sub, words", [
    ("simulate", ["usage: jaxtrip simulate", "CONFIG.toml", "--out", "--set", "--quiet", "examples:"]),
    ("params", ["usage: jaxtrip params", "--format", "examples:"]),
    ("check", ["usage: jaxtrip check", "--print", "examples:"]),
])
def test_subcommand_help(capsys, sub, words):
    with pytest.raises(SystemExit) as ei:
        cli.main([sub, "--help"])
    assert ei.value.code == 0
    out = capsys.readouterr().out
    for w in words:
        assert w in out


def test_no_subcommand(capsys):
    assert cli.main([]) == 2
    assert "usage: jaxtrip" in capsys.readouterr().err


def test_registry():
    assert list(cli.SUBCOMMANDS)[:3] == ["simulate", "check", "params"]


def test_bad_config_exit_2(capsys, bad, monkeypatch):
    monkeypatch.delitem(sys.modules, "jaxtrip.engines.runs", raising=False)
    assert cli.main(["simulate", str(bad)]) == 2
    cap = capsys.readouterr()
    assert cap.err == "error: unknown key 'well.tau0' = 5.0; did you mean 'well.tau_0'?\n"
    assert "Traceback" not in cap.err and cap.out == ""
    assert "jaxtrip.engines.runs" not in sys.modules  # config errors never import the model


@pytest.mark.parametrize("argv, message", [
    (["--set", "well.tau_0=-1"], "error: 'well.tau_0' = -1: must be >= 0 Pa"),
    (["--set", "mode=passive"], "error: 'mode' = \"passive\": unknown mode"),
    (["--set", "nonsense"], "error: '--set' = \"nonsense\": expected KEY=VALUE"),
])
def test_bad_override_exit_2(capsys, good, argv, message):
    assert cli.main(["check", str(good), *argv]) == 2
    assert capsys.readouterr().err.startswith(message)


def test_missing_and_unparsable_files(capsys, tmp_path):
    assert cli.main(["simulate", str(tmp_path / "nope.toml")]) == 2
    assert capsys.readouterr().err.startswith("error: config file not found: ")
    p = tmp_path / "syntax.toml"
    p.write_text("x = \n")
    assert cli.main(["check", str(p)]) == 2
    assert capsys.readouterr().err.startswith("error: cannot parse ")


def test_simulate_calls_runs(capsys, good, tmp_path, fake_runs):
    out = tmp_path / "out"
    assert cli.main(["simulate", str(good), "--out", str(out), "--set", "Hs=3", "--set", "run.seed=5"]) == 0
    (cfg, out_dir), = fake_runs
    assert out_dir.parent == out.parent and out_dir.name.startswith(".out.tmp-")   # built in a sibling ...
    assert not out_dir.exists() and (out / "trace.csv").is_file()                 # ... swapped in on success
    assert cfg.name == "calm" and cfg.seed == 5 and cfg.params.waves.Hs == 3.0 and cfg.mode == "active_cmc"
    resolved = load_config(out / "config.resolved.toml")
    assert resolved.params == cfg.params and resolved.seed == 5
    stdout = capsys.readouterr().out
    assert "progress from the model" in stdout and str(out) in stdout


def test_simulate_default_out_dir_and_quiet(capsys, good, tmp_path, fake_runs, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert cli.main(["simulate", str(good), "--quiet"]) == 0
    (_, out_dir), = fake_runs
    assert out_dir.parent == Path("results") and out_dir.name.startswith(".calm.tmp-")
    assert (tmp_path / "results" / "calm" / "config.resolved.toml").is_file()
    assert capsys.readouterr().out == ""


def test_simulate_extra_check_registered_by_model(capsys, good, tmp_path, fake_runs, monkeypatch):
    from jaxtrip.config import checks as C  # validate() reads checks.extra_checks

    def refuse(cfg):
        raise C.ConfigError("trip.v_peak", cfg.params.trip.v_peak, "reference infeasible")

    monkeypatch.setattr(C, "extra_checks", [refuse])
    assert cli.main(["simulate", str(good), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == "error: 'trip.v_peak' = 1.0: reference infeasible\n"
    assert fake_runs == [] and not (tmp_path / "o").exists()


def test_check(capsys, good, fake_runs):
    assert cli.main(["check", str(good)]) == 0
    assert "ok" in capsys.readouterr().out
    assert cli.main(["check", str(good), "--print", "--set", "dt=0.0025"]) == 0
    text = capsys.readouterr().out
    assert "[well]" in text and "dt = 0.0025" in text
    assert fake_runs == []


def test_params_listing(capsys):
    assert cli.main(["params"]) == 0
    out = capsys.readouterr().out
    assert "well.tau_0" in out and "Herschel-Bulkley yield point" in out and "Pa" in out
    assert "aliases:" in out and "active_cmc" in out
    assert cli.main(["params", "trip."]) == 0
    out = capsys.readouterr().out
    assert "trip.v_peak" in out and "well.tau_0" not in out
    assert cli.main(["params", "--format", "markdown", "well.tau"]) == 0
    assert "| `well.tau_0` | `5` | Pa |" in capsys.readouterr().out


def test_subprocess_bad_config(bad):
    env = {**os.environ, "JAX_PLATFORMS": "cpu"}
    r = subprocess.run([sys.executable, "-m", "jaxtrip.cli", "simulate", str(bad)], capture_output=True,
                       text=True, timeout=300, env=env)
    assert r.returncode == 2
    assert r.stderr.strip() == "error: unknown key 'well.tau0' = 5.0; did you mean 'well.tau_0'?"
    assert "Traceback" not in r.stderr


def test_use_host_cores_respects_xla_flags_unless_told(monkeypatch):
    key = "--xla_force_host_platform_device_count"
    monkeypatch.setenv("XLA_FLAGS", f"--xla_cpu_foo=1 {key}=3")
    assert cli.use_host_cores() == 0                       # a count the user set is kept
    assert os.environ["XLA_FLAGS"] == f"--xla_cpu_foo=1 {key}=3"
    assert cli.use_host_cores(2) == 2                      # --host-devices 2 replaces it
    assert os.environ["XLA_FLAGS"] == f"--xla_cpu_foo=1 {key}=2"
    assert cli.use_host_cores(1) == 1                      # one device: no count at all
    assert os.environ["XLA_FLAGS"] == "--xla_cpu_foo=1"
    monkeypatch.setenv("XLA_FLAGS", "")
    n = cli.use_host_cores()
    assert n == len(os.sched_getaffinity(0))
    assert (f"{key}={n}" in os.environ["XLA_FLAGS"]) == (n > 1)
