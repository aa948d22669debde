"""``jaxtrip params``: every parameter with its default, unit, symbol, meaning and both
ranges, searchable by name and description."""
from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import EXIT_OK, add_command


def setup(sub: Any) -> None:
    p = add_command(sub, "params", _cmd_params, help=_HELP, description=_DESCRIPTION, examples=_EXAMPLES)
    p.add_argument("pattern", nargs="?", default=None,
                   help="only parameters whose name or description contains this text (case-insensitive), "
                        "e.g. `mud`")
    p.add_argument("--format", choices=("text", "markdown"), default="text", help="output format")


#: ``jaxtrip params --help``: its one line in the command list, its description and examples.
_HELP = "list every parameter with its default, unit, symbol and meaning"
_DESCRIPTION = (
    "List every parameter a config can set, by its dotted name (group.field), with its\n"
    "default, SI unit, thesis symbol, valid range (refused outside), plausible range (warned\n"
    "outside) and meaning; then the drilling-terms keys ([well] hole_diameter, pipe_od, ...),\n"
    "the mud as reported ([well] plastic_viscosity, yield_point, fann), the units a value\n"
    "may be given in (\"5000 ft\"), the top-level keys (mode, aliases) and the [run] options.\n"
    "PATTERN keeps the parameters whose name or description contains it.")
_EXAMPLES = (
    "jaxtrip params",
    "jaxtrip params well.",
    "jaxtrip params mud",
    "jaxtrip params --format markdown > PARAMS.md",
)


def _short(v: Any) -> str:
    from ..config import format_value

    if isinstance(v, float):
        return f"{v:.6g}"
    return format_value(v, 40)


def _ranges(name: str) -> tuple[str, str, str]:
    """(valid, plausible, extra doc) of a parameter: the physical rule (refused outside) and
    the plausible range (warned outside), ``-`` when there is none; a list of choices goes to
    the description instead (it is no range)."""
    from ..config import param_plausible, param_rule

    rule = param_rule(name)
    extra = ""
    if "one of " in rule:
        head, _, choices = rule.partition("one of ")
        extra = f" (one of {choices})"
        rule = head.rstrip(", ") or "choice"
    return rule or "any", param_plausible(name) or "-", extra


def _geometry_rows(pattern: str | None) -> list[tuple[str, str, str, str]]:
    """(key, SI unit, example, meaning) of the drilling-terms keys matching ``pattern``."""
    from ..config import matches
    from ..config.geometry import GEOMETRY_KEYS

    return [(k, g.unit, f'"{g.example}"', g.doc) for k, g in GEOMETRY_KEYS.items() if matches(pattern, k, g.doc)]


def _mud_rows(pattern: str | None) -> list[tuple[str, str, str, str]]:
    """(key, SI unit, example, meaning) of the mud-report keys matching ``pattern``
    (:mod:`jaxtrip.config.mud_report`)."""
    from ..config import matches
    from ..config.mud_report import MUD_KEYS

    return [(k, m.unit, m.example if m.example.startswith("{") else f'"{m.example}"', m.doc)
            for k, m in MUD_KEYS.items() if matches(pattern, k, m.doc)]


def _schematic_rows(pattern: str | None) -> list[tuple[str, str, str, str]]:
    """(key, SI unit, example, meaning) of the well schematic's keys matching ``pattern``
    (:mod:`jaxtrip.config.schematic`)."""
    from ..config import matches
    from ..config.schematic import EXAMPLES, SCHEMATIC_KEYS

    return [(k, "m" if kind == "m" else "tables", EXAMPLES[k], doc)
            for k, (kind, doc) in SCHEMATIC_KEYS.items() if matches(pattern, k, doc)]


def _key_table(rows, title: str) -> list[str]:
    """The lines of a table of config-only keys ``(key, unit, example, doc)`` under ``title``
    (none without rows)."""
    if not rows:
        return []
    wk = max(len(k) for k, *_ in rows)
    wu = max(len(u) for _, u, *_ in rows)
    return ["", title] + [f"  {k:<{wk}}  {u:<{wu}}  {doc} (e.g. {ex})" for k, u, ex, doc in rows]


def _unit_lines(si_units: list[str]) -> list[str]:
    """One line per SI unit: the field units accepted for it (examples; any unit of the same
    dimension is)."""
    from ..config.units import UnitError, dimension_name, units_for

    lines = []
    for u in si_units:
        shown = units_for(u)
        if not shown:
            continue
        try:
            what = dimension_name(u)
        except UnitError:
            what = ""
        lines.append(f"  {u:<8} ({what}): " + ", ".join(f'"1 {x}"' if not x[0].isdigit() else f'"{x}"' for x in shown))
    return lines


def params_text(pattern: str | None = None) -> str:
    """Every parameter (optionally only those whose name or description contains
    ``pattern``, case-insensitive) as aligned text: default, SI unit, symbol, the physical
    range (``valid``: refused outside) and the plausible one (warned outside), meaning; then
    the drilling-terms keys and the units a value may be given in."""
    from ..config import ALIASES, KINDS, RUN_KEYS, describe_params, group_docs
    from ..engines.specs import TABLES
    from ..model.params import MODES

    rows = describe_params(pattern)
    geo = _geometry_rows(pattern)
    mud = _mud_rows(pattern)
    sch = _schematic_rows(pattern)
    if not rows and not geo and not mud and not sch:
        return f"no parameter name or description contains {pattern!r}\n"
    lines: list[str] = []
    if rows:
        head = ("name", "default", "unit", "symbol", "valid", "plausible")
        cells = []
        for r in rows:
            valid, plaus, _ = _ranges(r.name)
            cells.append((r.name, _short(r.default), r.unit or "", r.symbol or "", valid, plaus))
        w = [max(len(c[i]) for c in [head, *cells]) for i in range(len(head))]
        lines.append("  " + "  ".join(f"{h:<{w[i]}}" for i, h in enumerate(head)) + "  meaning")
        docs = group_docs()
        group = None
        for r, c in zip(rows, cells):
            g = r.name.split(".", 1)[0]
            if g != group:
                group = g
                lines += ["", f"[{g}]  {docs.get(g, '')}".rstrip()]
            extra = _ranges(r.name)[2]
            lines.append("  " + "  ".join(f"{x:<{w[i]}}" for i, x in enumerate(c)) + f"  {r.doc}{extra}")
    lines += _key_table(geo, "Drilling terms ([well] keys turned into the parameters above; giving a key and the "
                             "parameter it sets is refused, except mud_density, which an explicit rho_d / rho_a / "
                             "rho_bb overrides per column):")
    lines += _key_table(mud, "Mud as reported ([well] keys turned into well.tau_0, well.K_hb, well.n_hb; give the mud "
                             "one way: tau_0/K_hb/n_hb, plastic_viscosity + yield_point, or fann; well.K_hb also "
                             "takes a viscosity, \"30 cP\", with well.n_hb = 1):")
    lines += _key_table(sch, "Well schematic ([well] keys turned into well.schematic, L_d, L_bb, L_bha, m_bha, A_d, "
                             "lambda_d, A_w; depths from the rig floor; docs/own-well.md):")
    si_units = list(dict.fromkeys([r.unit for r in rows] + [u for _, u, *_ in geo]
                                  + [u for _, u, *_ in mud if u != "deg"]))
    unit_lines = _unit_lines(si_units)
    if unit_lines:
        lines += ["", "Units: a bare number is SI; a string \"NUMBER UNIT\" is converted when the unit's dimension "
                      "is the parameter's (\"5000 ft\", \"12 1/4 in\", \"10.8 ppg\"), e.g.:", *unit_lines]
    if not pattern:
        lines += ["", "Top-level keys:",
                  "  mode = " + " | ".join(f'"{m}"' for m in MODES)
                  + "   sets control.active / control.cmc_free: "
                  + ", ".join(f"{m} = ({a:g}, {c:g})" for m, (a, c) in MODES.items()),
                  "  aliases: " + ", ".join(f"{a} -> {k}" for a, k in ALIASES.items()),
                  "[run]  " + ", ".join(RUN_KEYS) + "; kind = " + " | ".join(f'"{k}"' for k in KINDS)
                  + ' (default "trip"), seed = integer >= 0 (default 0), name defaults to the file name',
                  "Engine tables (each parsed by its subcommand):"]
        w = max(len(t.name) for t in TABLES) + 2
        lines += [f"  {'[' + t.name + ']':<{w}}  {t.doc}" for t in TABLES]
    return "\n".join(lines) + "\n"


def params_markdown(pattern: str | None = None) -> str:
    """Every parameter as a Markdown table (for the docs' Params reference): name, default, SI unit, symbol,
    the physical range, the plausible range and the description; then the drilling-terms keys
    (a second table). ``pattern`` filters names and descriptions as in :func:`params_text`."""
    from ..config import describe_params

    def esc(s: str) -> str:
        return s.replace("|", "\\|")

    out = ["| name | default | unit | symbol | valid | plausible | description |", "|---|---|---|---|---|---|---|"]
    for r in describe_params(pattern):
        valid, plaus, extra = _ranges(r.name)
        out.append(f"| `{r.name}` | `{esc(_short(r.default))}` | {esc(r.unit)} | {esc(r.symbol)} | {esc(valid)} "
                   f"| {esc(plaus)} | {esc(r.doc + extra)} |")
    geo = _geometry_rows(pattern)
    if geo:
        out += ["", "| drilling-terms key | SI unit | example | sets |", "|---|---|---|---|"]
        out += [f"| `{k}` | {esc(u)} | `{esc(ex)}` | {esc(doc)} |" for k, u, ex, doc in geo]
    mud = _mud_rows(pattern)
    if mud:
        out += ["", "| mud-report key | SI unit | example | sets |", "|---|---|---|---|"]
        out += [f"| `{k}` | {esc(u)} | `{esc(ex)}` | {esc(doc)} |" for k, u, ex, doc in mud]
    sch = _schematic_rows(pattern)
    if sch:
        out += ["", "| well-schematic key | SI unit | example | meaning |", "|---|---|---|---|"]
        out += [f"| `{k}` | {esc(u)} | `{esc(ex)}` | {esc(doc)} |" for k, u, ex, doc in sch]
    return "\n".join(out) + "\n"


def _cmd_params(args: argparse.Namespace) -> int:
    text = params_markdown(args.pattern) if args.format == "markdown" else params_text(args.pattern)
    sys.stdout.write(text)
    return EXIT_OK
