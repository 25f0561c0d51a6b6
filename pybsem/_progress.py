"""A tiny progress report on stderr: ``label: done/total (pct) rate/s, ETA``.

On a terminal the line is redrawn in place (at most 10 times a second); otherwise (a log
file, CI) one line is printed every ``interval`` seconds and at the end.
"""

from __future__ import annotations

import sys
import time


def _fmt_time(s: float) -> str:
    if s != s or s == float("inf"):
        return "?"
    s = int(round(s))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


class Progress:
    def __init__(self, total: int, label: str = "", unit: str = "particles",
                 stream=None, enabled: bool = True, interval: float = 5.0):
        self.total = int(total)
        self.label = label
        self.unit = unit
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled and self.total > 0
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval = interval if not self.tty else 0.1
        self.done = 0
        self.t0 = time.perf_counter()
        self._last = self.t0  # the first line after one interval: short runs stay quiet
        self._printed = None  # the count last printed
        self._closed = False

    def _line(self) -> str:
        el = time.perf_counter() - self.t0
        rate = self.done / el if el > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        pct = 100.0 * self.done / self.total if self.total else 100.0
        head = f"{self.label}: " if self.label else ""
        tail = f"ETA {_fmt_time(eta)}" if self.done < self.total else f"{_fmt_time(el)}"
        return (f"{head}{self.done}/{self.total} {self.unit} ({pct:5.1f}%), "
                f"{rate:.3g}/s, {tail}")

    def update(self, n: int = 1) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self._last >= self.interval:
            self._last = now
            self._printed = self.done
            if self.tty:
                self.stream.write("\r" + self._line() + "\x1b[K")
            else:
                self.stream.write(self._line() + "\n")
            self.stream.flush()

    def close(self) -> None:
        if self._closed or not self.enabled:
            return
        self._closed = True
        if self._printed is not None and (self.tty or self._printed != self.done):
            self.stream.write(("\r" + self._line() + "\x1b[K\n") if self.tty
                              else (self._line() + "\n"))
            self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

