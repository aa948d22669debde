"""MkDocs hook: the generated parts of the site, from the code itself.

``<!-- jaxtrip:params -->`` in a page becomes :func:`jaxtrip.cli.params.params_markdown`
(every parameter with its default, unit, symbol, ranges and meaning, as ``jaxtrip params
--format markdown`` prints it); ``<!-- jaxtrip:help -->`` the ``--help`` of every command."""
from __future__ import annotations

import contextlib
import io


def _help() -> str:
    from jaxtrip import cli

    parts = []
    for sub in ("simulate", "check", "params", "sweep", "tune", "design", "operability", "plan", "compare",
                "bench", "cache"):
        buf = io.StringIO()
        with contextlib.redirect_stdout(buf), contextlib.suppress(SystemExit):
            cli.main([sub, "--help"])
        parts.append(f"## `jaxtrip {sub}`\n\n```text\n{buf.getvalue().rstrip()}\n```\n")
    return "\n".join(parts)


def on_page_markdown(markdown: str, **_kw) -> str:
    if "<!-- jaxtrip:params -->" in markdown:
        from jaxtrip.cli.params import params_markdown

        markdown = markdown.replace("<!-- jaxtrip:params -->", params_markdown())
    if "<!-- jaxtrip:help -->" in markdown:
        markdown = markdown.replace("<!-- jaxtrip:help -->", _help())
    return markdown
