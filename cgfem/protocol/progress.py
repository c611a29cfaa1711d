"""Progress display: a live status line on a terminal, plain log lines otherwise (stderr)."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, quiet: bool = False, total_days: int = 0, stream=None):
        self.quiet = quiet
        self.stream = stream or sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.t0 = time.perf_counter()
        self.total_days = total_days
        self.day_times: list[float] = []
        self._status_len = 0

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def eta(self, day: int) -> str:
        if not self.day_times:
            return "?"
        left = max(self.total_days + 1 - day, 0) * (sum(self.day_times) / len(self.day_times))
        return f"{left:.0f} s"

    def status(self, day, step, detail: str = "") -> None:
        """Frequent updates: only shown on a terminal (overwritten in place)."""
        if self.quiet or not self.tty:
            return
        line = (f"day {day}/{self.total_days} | {step} {detail} | elapsed {self.elapsed():.0f} s "
                f"| ETA {self.eta(day)}")
        pad = max(self._status_len - len(line), 0)
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._status_len = len(line)

    def log(self, msg: str) -> None:
        if self.quiet:
            return
        if self.tty and self._status_len:
            self.stream.write("\r" + " " * self._status_len + "\r")
            self._status_len = 0
        self.stream.write(f"[{self.elapsed():7.1f} s] {msg}\n")
        self.stream.flush()
