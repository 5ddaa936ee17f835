"""A progress bar with ETA on stderr (no dependency).  On a terminal it redraws one line;
into a file or pipe it prints a line at most every ``every_s`` seconds, so logs stay short."""

from __future__ import annotations

import sys
import time


def _fmt_s(s: float) -> str:
    s = max(0.0, s)
    if s < 60:
        return f"{s:.0f}s"
    if s < 3600:
        return f"{int(s // 60)}m{int(s % 60):02d}s"
    return f"{int(s // 3600)}h{int(s % 3600 // 60):02d}m"


class Progress:
    def __init__(self, total: int, label: str = "bench", stream=None, width: int = 28,
                 every_s: float = 5.0, enabled: bool = True):
        self.total = max(0, int(total))
        self.done = 0
        self.failed = 0
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.every_s = every_s
        self.enabled = enabled and self.total > 0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self._last = -1e9

    def line(self) -> str:
        el = time.perf_counter() - self.t0
        frac = self.done / self.total if self.total else 1.0
        fill = int(round(frac * self.width))
        eta = el / self.done * (self.total - self.done) if self.done else float("nan")
        eta_s = _fmt_s(eta) if self.done else "?"
        bad = f", {self.failed} failed" if self.failed else ""
        return (f"{self.label} [{'#' * fill}{'.' * (self.width - fill)}] {self.done}/{self.total} "
                f"{100 * frac:3.0f}% {_fmt_s(el)} elapsed, ETA {eta_s}{bad}")

    def update(self, ok: bool = True) -> None:
        self.done += 1
        self.failed += 0 if ok else 1
        self.tick(force=self.done == self.total)

    def tick(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.tty:
            if force or now - self._last >= 0.2:
                self.stream.write("\r" + self.line())
                self.stream.flush()
                self._last = now
        elif force or now - self._last >= self.every_s:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last = now

    def close(self) -> None:
        if self.enabled and self.tty:
            self.stream.write("\n")
            self.stream.flush()
