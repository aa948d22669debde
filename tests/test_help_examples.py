"""Issue 14 [Usability], documentation: every config named by a ``--help`` example exists and
passes ``jaxtrip check`` (the report: ``simulate --help`` named a config that did not exist)."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from jaxtrip import cli

ROOT = Path(__file__).resolve().parents[1]


def _epilogs() -> dict[str, str]:
    parser = cli.build_parser()
    out = {"jaxtrip": parser.epilog or ""}
    for action in parser._subparsers._group_actions:           # the subcommands
        for name, sub in action.choices.items():
            out[name] = sub.epilog or ""
    return out


def test_every_subcommand_has_examples():
    eps = _epilogs()
    assert {"simulate", "sweep", "tune", "operability", "check", "params", "bench", "compare", "cache"} <= set(eps)
    for name, text in eps.items():
        assert text.startswith("examples:"), name


@pytest.mark.parametrize("config", sorted({m for t in _epilogs().values()
                                           for m in re.findall(r"(sweeps/[\w.-]+\.toml)", t)}))
def test_configs_named_in_help_exist_and_check(config, monkeypatch):
    monkeypatch.chdir(ROOT)
    assert (ROOT / config).is_file(), config
    assert cli.main(["check", config, "-q"]) == 0
