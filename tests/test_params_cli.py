"""`jaxtrip params`: search in names and descriptions, whole headings, both ranges per entry,
the drilling-terms keys and the units accepted."""
from __future__ import annotations

import dataclasses

import pytest

from jaxtrip import cli
from jaxtrip import config as C
from jaxtrip.config.geometry import GEOMETRY_KEYS
from jaxtrip.model.params import Params


def run(capsys, *argv) -> str:
    assert cli.main(["params", *argv]) == 0
    return capsys.readouterr().out


def entry(out: str, name: str) -> str:
    lines = [ln for ln in out.splitlines() if ln.strip().startswith(name + " ")]
    assert len(lines) == 1, (name, lines)
    return lines[0]


@pytest.mark.parametrize("pattern", ["mud", "MUD", "Mud"])
def test_search_matches_descriptions_case_insensitively(capsys, pattern):
    out = run(capsys, pattern)
    for name in ("well.rho_d", "well.rho_a", "well.rho_bb", "well.beta_a", "well.mud_density"):
        assert name in out
    assert "well.tau_0" not in out and "hoist.R_a" not in out


def test_search_by_name_still_works(capsys):
    out = run(capsys, "trip.")
    assert "trip.v_peak" in out and "well.tau_0" not in out
    assert [r.name for r in C.describe_params("TAU_0")] == ["well.tau_0"]
    assert len(C.describe_params()) == len(C.param_names())


def test_no_match(capsys):
    assert run(capsys, "zzqqx") == "no parameter name or description contains 'zzqqx'\n"


def test_headings_are_whole(capsys):
    out = run(capsys)
    for g in dataclasses.fields(Params):
        doc = " ".join(g.default_factory.__doc__.strip().split("\n\n")[0].split())
        assert f"[{g.name}]  {doc}" in out.splitlines()
    # the trip group's heading spans two docstring lines
    assert "each followed by ``t_connection`` seconds in slips." in out


def test_every_entry_shows_both_ranges(capsys):
    out = run(capsys)
    header = next(ln for ln in out.splitlines() if ln.strip().startswith("name "))
    assert "valid" in header and "plausible" in header
    for name in C.param_names():
        line = entry(out, name)
        rng = C._FIELDS[name].metadata.get("plausible")
        if rng is not None:
            assert f"[{rng[0]:g}, {rng[1]:g}]" in line, line
        rule = C.param_rule(name)
        if rule and "one of" not in rule:
            assert rule in line, line
    line = entry(out, "well.A_w")
    assert "> 0" in line


def test_drilling_terms_and_units_listed(capsys):
    out = run(capsys)
    for key, g in GEOMETRY_KEYS.items():
        assert f'{key} ' in out and f'"{g.example}"' in out
    assert '"1 ppg"' in out and '"1 sg"' in out and '"1 lbf/100ft^2"' in out and '"1 in"' in out
    assert "a bare number is SI" in out
    out = run(capsys, "hole")
    assert "well.hole_diameter" in out and "well.A_w" in out and '"1 in"' in out


def test_markdown_has_both_ranges_and_the_drilling_terms(capsys):
    out = run(capsys, "--format", "markdown")
    assert out.startswith("| name | default | unit | symbol | valid | plausible | description |")
    assert "| `well.tau_0` | `5` | Pa |" in out
    assert "| `well.hole_diameter` | m | `\"12.25 in\"` |" in out
    out = run(capsys, "--format", "markdown", "mud")
    assert "`well.rho_a`" in out and "`well.mud_density`" in out and "`hoist.R_a`" not in out
