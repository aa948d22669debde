"""The progress printer of the batched engines (:class:`Progress`): a bar per chunk on stderr."""
from __future__ import annotations

import sys

__all__ = ["Progress"]


class Progress:
    """A progress bar per chunk on stderr (a redrawn line on a terminal, one line per chunk
    otherwise)."""

    def __init__(self, total_chunks: int, total_scen: int, enabled: bool, stream=None, label: str = "sweep"):
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.total_chunks, self.total_scen = total_chunks, total_scen
        self.done_chunks = self.done_scen = 0
        self.label = label
        self.computed = 0
        self.compute_s = 0.0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def note(self, msg: str) -> None:
        if self.enabled:
            if self.tty:
                self.stream.write("\r\x1b[K")
            self.stream.write(f"{self.label}: {msg}\n")
            self.stream.flush()

    def advance(self, n_scen: int, computed: bool, seconds: float = 0.0) -> None:
        self.done_chunks += 1
        self.done_scen += n_scen
        if computed:
            self.computed += n_scen
            self.compute_s += seconds
        if not self.enabled:
            return
        frac = self.done_chunks / max(self.total_chunks, 1)
        width = 30
        bar = "#" * int(round(frac * width)) + "." * (width - int(round(frac * width)))
        rate = self.computed / self.compute_s if self.compute_s > 0 else 0.0
        left = self.total_scen - self.done_scen
        eta = f", ETA {left / rate:.0f} s" if rate > 0 and left > 0 else ""
        text = (f"{self.label}: [{bar}] {self.done_chunks}/{self.total_chunks} chunks, "
                f"{self.done_scen}/{self.total_scen} scenarios, {rate:.1f} scen/s{eta}")
        if self.tty:
            self.stream.write("\r\x1b[K" + text + ("\n" if self.done_chunks == self.total_chunks else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


#: The name of earlier versions (``jaxtrip.sweep._Progress``).
_Progress = Progress
