"""Sum up the suite's compile log (``JAXTRIP_TEST_COMPILE_LOG=DIR python -m pytest``, see
``tests/conftest.py``): ``python tests/compile_log.py DIR`` prints the backend compiles (all,
and those of a second or more), the persistent-cache hits and the time they saved, the
tracing and lowering time, and the modules that spent most on compiles."""
from __future__ import annotations

import collections
import sys
from pathlib import Path


def summary(folder: str, top: int = 15) -> str:
    rows = []
    for f in sorted(Path(folder).glob("compiles-*.tsv")):
        for line in f.read_text().splitlines():
            test, event, seconds = line.split("\t")
            rows.append((test, event, float(seconds)))
    total = lambda suffix: sum(s for _, e, s in rows if e.endswith(suffix))  # noqa: E731
    comp = [(t, s) for t, e, s in rows if e.endswith("backend_compile_duration")]
    big = [s for _, s in comp if s >= 1.0]
    hits = sum(1 for _, e, _ in rows if e.endswith("cache_hits"))
    out = [f"backend compiles: {len(comp)}, {sum(s for _, s in comp):.0f} s; of a second or more: {len(big)}, "
           f"{sum(big):.0f} s",
           f"persistent-cache hits: {hits}, {total('compile_time_saved_sec'):.0f} s saved",
           f"tracing {total('jaxpr_trace_duration'):.0f} s, lowering {total('jaxpr_to_mlir_module_duration'):.0f} s"]
    per_module = collections.Counter()
    for t, s in comp:
        per_module[t.split("::")[0]] += s
    out += [f"{s:7.0f} s  {m}" for m, s in per_module.most_common(top)]
    return "\n".join(out)


if __name__ == "__main__":
    print(summary(sys.argv[1]))
