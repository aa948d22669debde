"""The documentation (#32): the site in docs/ builds with MkDocs with warnings as errors, the
guide to the outputs names every column a summary can have, and the commands and code blocks
of the README and the docs work.

Commands: every ``jaxtrip ...`` line of a ``bash`` block parses with the tool's own parser and
names configs that exist; ``check``, ``params``, ``compare``, ``--help`` and the sweeps' dry
runs are run as written (``--out`` to a temporary folder); a ``simulate`` or a sweep that
computes is run as ``check`` with the same config and ``--set`` values (what it validates
before compute; the runs themselves are tested elsewhere, and ``--probe`` compiles: it is left
out of the dry run). Python blocks are executed, in a temporary folder that holds ``sweeps/``."""
from __future__ import annotations

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from jaxtrip import cli

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def _blocks(lang: str) -> list[tuple[str, str]]:
    return [(p.relative_to(ROOT).as_posix(), b) for p in PAGES
            for b in re.findall(rf"```{lang}\n(.*?)```", p.read_text(), re.S)]


def _commands() -> list[tuple[str, list[str]]]:
    out = []
    for page, block in _blocks("bash"):
        for line in block.splitlines():
            for part in line.split("&&"):
                part = part.strip()
                part = part[len(".venv/bin/"):] if part.startswith(".venv/bin/") else part
                if part.startswith("jaxtrip"):
                    out.append((page, shlex.split(part, comments=True)[1:]))
    return out


def test_the_site_builds_with_warnings_as_errors(tmp_path):
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path / "site")],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    params = (tmp_path / "site" / "reference" / "params" / "index.html").read_text()
    assert "well.tau_0" in params and "control.zeta" in params           # generated from the metadata
    api = (tmp_path / "site" / "reference" / "api" / "index.html").read_text()
    assert "in_output_units" in api and "simulate_trip" in api            # generated from the docstrings


def test_the_readme_is_short_and_starts_with_the_two_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) < 200
    first, second = text.split("```bash\n", 1)[1].splitlines()[:2]
    assert ".venv/bin/jaxtrip sweep sweeps/table_8_2.toml" in first and second.endswith("-m pytest")
    assert (ROOT / ".ci" / "run").read_text().rstrip().endswith(second.split("&& ", 1)[1])


def test_the_outputs_guide_names_every_summary_column():
    from jaxtrip.engines.sweep.columns import EMW_COLUMNS, METRIC_COLUMNS, MPD_COLUMNS, SUMMARY_COLUMNS
    from jaxtrip.model.metric_units import OUTPUT_UNITS

    guide = (ROOT / "docs" / "outputs.md").read_text()
    optional = {name for name, _ in OUTPUT_UNITS.values()} - {
        "p_static_bar", "p_win_std_bar", "soft_dp_bar", "soft_rms_persist_bar", "soft_slips_swing_bar",
        "stand_travel_m", "stand_travel_frac", "stand_time_s"}           # the tuner's and metrics.json's
    for col in (*SUMMARY_COLUMNS, *METRIC_COLUMNS, *MPD_COLUMNS, *EMW_COLUMNS, *optional, "status", "flags"):
        assert f"`{col}`" in guide, col
    assert "swab" in guide and "surge" in guide and "[t1, t2]" in guide


@pytest.mark.parametrize("page, argv", _commands(), ids=lambda x: " ".join(x) if isinstance(x, list) else x)
def test_every_documented_command_works(page, argv, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    if argv == ["--help"] or "--help" in argv:
        with pytest.raises(SystemExit) as e:
            cli.main(argv)
        assert e.value.code == 0
        return
    args = cli.build_parser().parse_args(argv)                         # parses as written
    config = getattr(args, "config", None)
    if config is not None:
        assert (ROOT / config).is_file(), config
    if "--out" in argv:
        argv = [*argv[:argv.index("--out") + 1], str(tmp_path / "out"), *argv[argv.index("--out") + 2:]]
    argv = [a for a in argv if a not in ("--force", "--probe")]
    cmd = argv[0]
    if cmd in ("sweep", "operability", "plan"):
        argv = [*argv, "--dry-run"] if "--dry-run" not in argv else argv
    elif cmd in ("simulate", "tune", "design"):
        sets = [x for i, a in enumerate(argv) if a == "--set" for x in ("--set", argv[i + 1])]
        argv = ["check", argv[1], *sets]
    assert cli.main(argv) == 0, capsys.readouterr().err
    if cmd == "compare":
        assert (tmp_path / "out").stat().st_size > 10_000


@pytest.mark.parametrize("page, code", _blocks("python"), ids=lambda x: x if isinstance(x, str) and len(x) < 40 else "")
def test_every_python_block_runs(page, code, tmp_path, monkeypatch):
    (tmp_path / "sweeps").symlink_to(ROOT / "sweeps")
    monkeypatch.chdir(tmp_path)
    exec(compile(code, page, "exec"), {"__name__": "__docs__"})
