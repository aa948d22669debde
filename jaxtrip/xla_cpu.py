"""XLA:CPU compile options chosen from the CPU: the vector width of the compiled loops.

XLA emits 256-bit vectors by default, also on a CPU with AVX-512. Measured on a 2-core AMD
EPYC with ``avx512f`` (JAX 0.10.2, issue #31): 512-bit vectors make the string/well step
0.85x as long in the batch-major layout this package uses, and change about one float32 ulp
in 5 of 22 metrics. So :func:`vector_width` is 512 where ``/proc/cpuinfo`` lists ``avx512f``
and XLA's default elsewhere (an AVX2 CPU compiles exactly as before: no option is passed).
``JAXTRIP_VECTOR_WIDTH=256`` (or ``512``) chooses it instead, e.g. to reproduce on an
AVX-512 host the bits of results computed on an AVX2 one. Fast-math is never turned on.

The option applies to the programs of :func:`jaxtrip.cache.compile_program` (every sweep,
operability and plan program, and ``jaxtrip bench``); the chosen width is part of the
program store's key (:func:`jaxtrip.cache.program_key`). Single runs and the gradient
engines compile through ``jax.jit`` with XLA's default.
"""
from __future__ import annotations

import functools
import os
from pathlib import Path

__all__ = ["VECTOR_WIDTH_ENV", "cpu_flags", "vector_width", "compile_options"]

#: Environment variable that sets the vector width (256 or 512) instead of the CPU's.
VECTOR_WIDTH_ENV = "JAXTRIP_VECTOR_WIDTH"


@functools.lru_cache(maxsize=1)
def cpu_flags() -> frozenset[str]:
    """The CPU's feature flags (``/proc/cpuinfo``; empty where there is none)."""
    info = Path("/proc/cpuinfo")
    if not info.is_file():
        return frozenset()
    flags: set[str] = set()
    for line in info.read_text(errors="replace").splitlines():
        if line.startswith("flags"):
            flags.update(line.split(":", 1)[-1].split())
    return frozenset(flags)


def vector_width() -> int | None:
    """The preferred vector width [bits] of XLA:CPU compiles: ``$JAXTRIP_VECTOR_WIDTH`` (256
    or 512; anything else is a one-line ``ValueError``), else 512 on a CPU with AVX-512F,
    else ``None`` (XLA's default)."""
    given = os.environ.get(VECTOR_WIDTH_ENV, "").strip()
    if given:
        if given not in ("256", "512"):
            raise ValueError(f"{VECTOR_WIDTH_ENV} = {given!r}: expected 256 or 512 (bits)")
        return int(given)
    return 512 if "avx512f" in cpu_flags() else None


def compile_options(device) -> dict:
    """``compiler_options`` for compiling a program for ``device``: the vector width on a
    CPU device where one is chosen (:func:`vector_width`), else none."""
    if getattr(device, "platform", None) != "cpu":
        return {}
    width = vector_width()
    return {} if width is None else {"xla_cpu_prefer_vector_width": width}
