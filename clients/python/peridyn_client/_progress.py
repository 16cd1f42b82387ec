"""A one-line progress bar on a terminal's stderr; silent when stderr is not a terminal (a log
file, a notebook's captured stream, a CI job), so that scripts' output stays clean."""

from __future__ import annotations

import sys
import time
from typing import Optional, TextIO

_WIDTH = 28
_MIN_INTERVAL_S = 0.1  # redraws per second are bounded: a fast job sends many progress events


class ProgressBar:
    def __init__(self, label: str, enabled: bool, stream: Optional[TextIO] = None) -> None:
        self.stream = stream or sys.stderr
        isatty = getattr(self.stream, "isatty", None)
        self.enabled = bool(enabled) and callable(isatty) and bool(isatty())
        self.label = label
        self._last_draw = 0.0
        self._shown = 0
        self._pending: Optional[str] = None
        self._line = ""  # the line on the terminal now

    def update(self, fraction: Optional[float], text: str, force: bool = False) -> None:
        if not self.enabled:
            return
        f = min(1.0, max(0.0, fraction or 0.0))
        filled = int(round(f * _WIDTH))
        line = f"{self.label} [{'#' * filled}{'.' * (_WIDTH - filled)}] {f * 100:5.1f}% {text}"
        if line == self._line:
            self._pending = None  # what is shown is current again
            return
        now = time.monotonic()
        if not force and now - self._last_draw < _MIN_INTERVAL_S:
            self._pending = line
            return
        self._draw(line)
        self._last_draw = now

    def _draw(self, line: str) -> None:
        pad = max(0, self._shown - len(line))
        self.stream.write("\r" + line + " " * pad)
        self.stream.flush()
        self._shown = len(line)
        self._line = line
        self._pending = None

    def close(self) -> None:
        if not self.enabled or not self._shown and self._pending is None:
            return
        if self._pending is not None:
            self._draw(self._pending)
        self.stream.write("\n")
        self.stream.flush()
        self._shown = 0


def eta_text(eta_s: Optional[float]) -> str:
    if eta_s is None:
        return ""
    s = int(round(eta_s))
    return f"eta {s // 60}m{s % 60:02d}s" if s >= 60 else f"eta {s}s"
