"""Issue 18 [Performance], the persistent compilation cache: on by default in
$JAXTRIP_CACHE_DIR, a second run reads its programs back (and says so), identical results, and
a corrupt or unusable cache never fails a run. Uses the hoist-only validation run (a 5 s
compile) in subprocesses, each with its own cache folder; the sweep engine's program store
with a two-scenario sweep."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import hashlib
import json

from jaxtrip import cache

ROOT = Path(__file__).resolve().parents[1]
CFG = ROOT / "sweeps" / "hoist_validation.toml"


def _simulate(out: Path, cache_dir: Path, *extra: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "JAXTRIP_CACHE_DIR": str(cache_dir)}
    return subprocess.run([sys.executable, "-m", "jaxtrip.cli", "simulate", str(CFG), "--out", str(out), "--force",
                           *extra], env=env, capture_output=True, text=True, timeout=300, cwd=ROOT)


def test_second_run_reads_the_cache_and_gives_the_same_numbers(tmp_path):
    cdir = tmp_path / "cache"
    r1 = _simulate(tmp_path / "a", cdir)
    assert r1.returncode == 0, r1.stderr[-2000:]
    assert "read from the compilation cache" not in r1.stderr
    n = cache.info(cdir)["entries"]
    assert n >= 1
    r2 = _simulate(tmp_path / "b", cdir)
    assert r2.returncode == 0, r2.stderr[-2000:]
    hit = [ln for ln in r2.stderr.splitlines() if "read from the compilation cache" in ln]
    assert len(hit) == 1 and str(cdir) in hit[0]
    assert (tmp_path / "a" / "trace.csv").read_bytes() == (tmp_path / "b" / "trace.csv").read_bytes()
    # --no-cache compiles afresh and says nothing about the cache
    before = {p: p.stat().st_mtime_ns for p in cdir.rglob("*")}
    r3 = _simulate(tmp_path / "c", cdir, "--no-cache")
    assert r3.returncode == 0 and "compilation cache" not in r3.stderr
    assert {p: p.stat().st_mtime_ns for p in cdir.rglob("*")} == before      # nothing written
    # a corrupt entry: JAX warns and compiles; the run succeeds with the same numbers
    for p in cdir.rglob("*"):
        if p.is_file():
            p.write_bytes(b"not an executable")
    r4 = _simulate(tmp_path / "d", cdir)
    assert r4.returncode == 0, r4.stderr[-2000:]
    assert (tmp_path / "d" / "trace.csv").read_bytes() == (tmp_path / "a" / "trace.csv").read_bytes()


def test_an_unusable_cache_folder_warns_in_one_line_and_the_run_goes_on(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    r = _simulate(tmp_path / "out", blocker / "cache")
    assert r.returncode == 0, r.stderr[-2000:]
    warn = [ln for ln in r.stderr.splitlines() if "compilation cache" in ln]
    assert len(warn) == 1 and "not usable" in warn[0] and "compiling without it" in warn[0]
    assert (tmp_path / "out" / "trace.csv").is_file()


def test_cache_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv("JAXTRIP_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "jaxtrip"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert cache.cache_dir() == Path.home() / ".cache" / "jaxtrip"
    monkeypatch.setenv("JAXTRIP_CACHE_DIR", str(tmp_path / "mine"))
    assert cache.cache_dir() == tmp_path / "mine"


def test_cache_info_and_clear(tmp_path, monkeypatch, capsys):
    from jaxtrip import cli

    d = tmp_path / "c"
    (d / "sub").mkdir(parents=True)
    (d / "sub" / "entry").write_bytes(b"x" * 2048)
    monkeypatch.setenv("JAXTRIP_CACHE_DIR", str(d))
    assert cli.main(["cache", "info"]) == 0
    out = capsys.readouterr().out
    assert str(d) in out and "entries: 1" in out
    assert cli.main(["cache", "clear"]) == 0
    assert "1 file(s) removed" in capsys.readouterr().out and not d.exists()


_TWO = """[run]
title = "two scenarios"
seed = 1
[sweep]
mode = ["active"]
Hs = [4.0, 6.0]
seeds = 1
"""


def _sweep(cfg: Path, out: Path, cache_dir: Path, *extra: str, devices: int = 1) -> subprocess.CompletedProcess:
    """The sweep (one program to compile and store) on ``devices`` XLA host devices."""
    env = {**os.environ, "JAX_PLATFORMS": "cpu", "JAXTRIP_CACHE_DIR": str(cache_dir),
           "XLA_FLAGS": f"--xla_force_host_platform_device_count={devices}"}
    return subprocess.run([sys.executable, "-m", "jaxtrip.cli", "sweep", str(cfg), "--out", str(out), "--force",
                           "--lanes", "1", "--no-progress", *extra],
                          env=env, capture_output=True, text=True, timeout=600, cwd=ROOT)


def _intact(path: Path) -> bool:
    """A program file whose payload matches its stored sha256 (the store's own check)."""
    _head, digest, _meta, payload = path.read_bytes().split(b"\n", 3)
    return hashlib.sha256(payload).hexdigest().encode() == digest


def test_a_sweep_in_a_fresh_process_runs_its_stored_programs_without_tracing(tmp_path):
    cfg = tmp_path / "two.toml"
    cfg.write_text(_TWO)
    cdir = tmp_path / "cache"
    # two devices, one scenario each: compiled once (one JAX entry of the sweep's program)
    # and loaded onto the second device
    r1 = _sweep(cfg, tmp_path / "a", cdir, devices=2)
    assert r1.returncode == 0, r1.stderr[-2000:]
    assert "read from the compilation cache" not in r1.stderr
    assert len(json.loads((tmp_path / "a" / "manifest.json").read_text())["local_devices"]) == 2
    programs = sorted((cdir / "programs").glob("*.bin"))
    assert len(programs) == 1 and _intact(programs[0])
    assert len([p for p in cdir.iterdir() if p.name.startswith("jit_one-")]) == 1
    # JAX's own entries set aside: a hit can only come from the program store, and nothing is
    # traced or compiled (no JAX entry is written back)
    aside = tmp_path / "aside"
    aside.mkdir()
    for p in [p for p in cdir.iterdir() if p.is_file()]:
        p.rename(aside / p.name)
    r2 = _sweep(cfg, tmp_path / "b", cdir, devices=2)
    assert r2.returncode == 0, r2.stderr[-2000:]
    hit = [ln for ln in r2.stderr.splitlines() if "read from the compilation cache" in ln]
    assert len(hit) == 1 and hit[0].startswith(f"jaxtrip: {len(programs)} compiled program(s)")
    assert not [p for p in cdir.iterdir() if p.is_file()]
    summary = (tmp_path / "a" / "summary.csv").read_bytes()
    assert (tmp_path / "b" / "summary.csv").read_bytes() == summary
    # a damaged program: one warning line, removed, the same numbers. Device 0's executable
    # comes from JAX's entry, which XLA:CPU re-serializes without its kernels, so it is
    # neither stored nor copied; device 1 is compiled in full (a second JAX entry) and stored
    # under the same key
    for p in aside.iterdir():
        p.rename(cdir / p.name)
    blob = bytearray(programs[0].read_bytes())
    blob[-100] ^= 0xFF
    programs[0].write_bytes(bytes(blob))
    r3 = _sweep(cfg, tmp_path / "c", cdir, devices=2)
    assert r3.returncode == 0, r3.stderr[-2000:]
    warn = [ln for ln in r3.stderr.splitlines() if "stored program" in ln]
    assert len(warn) == 1 and "removed, compiling it afresh" in warn[0]
    assert (tmp_path / "c" / "summary.csv").read_bytes() == summary
    assert sorted((cdir / "programs").glob("*.bin")) == programs and _intact(programs[0])
    assert len([p for p in cdir.iterdir() if p.name.startswith("jit_one-")]) == 2
    # one device (no JAX entry is used or written: the program comes from the store): the
    # stored program runs, so it holds its kernels, and its key does not depend on the device
    # count
    r3b = _sweep(cfg, tmp_path / "c2", cdir, devices=1)
    assert r3b.returncode == 0, r3b.stderr[-2000:]
    assert "stored program" not in r3b.stderr and "1 compiled program(s) read from the compilation cache" in r3b.stderr
    assert len([p for p in cdir.iterdir() if p.name.startswith("jit_one-")]) == 2
    assert (tmp_path / "c2" / "summary.csv").read_bytes() == summary
    # --no-cache: no folder, no file
    fresh = tmp_path / "unused-cache"
    r4 = _sweep(cfg, tmp_path / "d", fresh, "--no-cache")
    assert r4.returncode == 0, r4.stderr[-2000:]
    assert not fresh.exists() and "compilation cache" not in r4.stderr
    assert (tmp_path / "d" / "summary.csv").read_bytes() == summary


def _tiny_program():
    import jax
    import jax.numpy as jnp

    f = jax.jit(lambda x: jnp.sin(x) * 2.0 + jnp.cumsum(x))
    x = jnp.linspace(0.0, 3.0, 64, dtype=jnp.float32)
    return f, x, (lambda dev: f.lower(jax.ShapeDtypeStruct(x.shape, x.dtype,
                                                           sharding=jax.sharding.SingleDeviceSharding(dev))))


def test_one_compile_is_copied_onto_the_other_devices(capsys):
    import jax
    import numpy as np

    f, x, lower = _tiny_program()
    d0 = jax.devices()[0]
    compiled = []
    exes = cache.compile_program(None, lambda d: compiled.append(d) or lower(d), [d0, d0, d0], 0.0)
    assert len(compiled) == 1 and len(exes) == 3          # one XLA compile, three executables
    want = np.asarray(f(x))
    for exe in exes:
        assert np.array_equal(np.asarray(exe(x)), want)
    assert capsys.readouterr().err == ""


def test_a_backend_that_refuses_the_copy_compiles_each_device(monkeypatch, capsys):
    import jax
    import numpy as np

    def refuse(*_a):
        raise RuntimeError("device assignment not accepted")

    monkeypatch.setattr(cache, "on_device", refuse)
    f, x, lower = _tiny_program()
    d0 = jax.devices()[0]
    compiled = []
    exes = cache.compile_program(None, lambda d: compiled.append(d) or lower(d), [d0, d0], 0.0)
    assert len(compiled) == 2
    assert all(np.array_equal(np.asarray(e(x)), np.asarray(f(x))) for e in exes)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not copied to the other devices (RuntimeError" in err[0]


def test_the_vector_width_follows_the_cpu_and_is_in_the_program_key(monkeypatch, tmp_path):
    """512-bit vectors where the CPU has AVX-512F, XLA's default elsewhere; the environment
    variable chooses; the width is part of the store's key; a 512-bit compile agrees with
    the default one to float32 rounding (it runs on an AVX2 CPU too: LLVM splits the vectors)."""
    import jax
    import numpy as np
    import pytest

    from jaxtrip import xla_cpu

    monkeypatch.delenv(xla_cpu.VECTOR_WIDTH_ENV, raising=False)
    monkeypatch.setattr(xla_cpu, "cpu_flags", lambda: frozenset({"sse2", "avx2", "avx512f"}))
    assert xla_cpu.vector_width() == 512
    cpu = jax.devices("cpu")[0]
    assert xla_cpu.compile_options(cpu) == {"xla_cpu_prefer_vector_width": 512}
    monkeypatch.setattr(xla_cpu, "cpu_flags", lambda: frozenset({"sse2", "avx2"}))
    assert xla_cpu.vector_width() is None and xla_cpu.compile_options(cpu) == {}
    monkeypatch.setenv(xla_cpu.VECTOR_WIDTH_ENV, "128")
    with pytest.raises(ValueError, match=r"^JAXTRIP_VECTOR_WIDTH = '128': expected 256 or 512"):
        xla_cpu.vector_width()
    keys = {}
    monkeypatch.setitem(cache._PROGRAMS, "dir", tmp_path)
    for w in ("256", "512"):
        monkeypatch.setenv(xla_cpu.VECTOR_WIDTH_ENV, w)
        keys[w] = cache.program_key("same program")
    assert keys["256"] != keys["512"]
    monkeypatch.setitem(cache._PROGRAMS, "dir", None)
    f, x, lower = _tiny_program()
    exe, = cache.compile_program(None, lower, [cpu], 0.0)              # 512 bits (set above)
    np.testing.assert_allclose(np.asarray(exe(x)), np.asarray(f(x)), rtol=1e-6, atol=1e-6)
