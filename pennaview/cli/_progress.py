"""Progress on stderr for the long commands (``cine``, ``batch``, ``compare``).

On a terminal one line is redrawn in place (at most four times a second); anywhere else (a
log file, a pipe, a CI job) a plain line is written at every tenth of the work, so a log
shows ``10 %``, ``20 %``, ... and never a carriage return. ``--quiet`` turns both off.
"""

from __future__ import annotations

import math
import sys
import time

from pennaview.cli._common import clock

__all__ = ["ProgressLine"]


class ProgressLine:
    """Count items done and show it on stderr (a :class:`pennaview.cine.CineProgress`).

    Parameters
    ----------
    unit : str
        What is counted (``"frames"``, ``"inputs"``).
    enabled : bool
        False (``--quiet``) shows nothing.
    tty : bool, optional
        Whether stderr is a terminal; default: asked of ``sys.stderr``.
    label : str
        Put before every line (``"measuring "``).
    every_s : float
        On a terminal, the shortest time between two redraws, seconds.

    Examples
    --------
    >>> import io, contextlib
    >>> buf = io.StringIO()
    >>> with contextlib.redirect_stderr(buf):
    ...     p = ProgressLine("frames", tty=False)
    ...     p.start(20)
    ...     for _ in range(20):
    ...         p.step()
    ...     p.done()
    >>> [line.split("  ")[0] for line in buf.getvalue().splitlines()][:3], len(buf.getvalue().splitlines())
    (['2/20 frames (10 %)', '4/20 frames (20 %)', '6/20 frames (30 %)'], 10)
    """

    def __init__(self, unit: str = "frames", *, enabled: bool = True, tty: bool | None = None,
                 label: str = "", every_s: float = 0.25) -> None:
        self.unit = unit
        self.enabled = self._wanted = enabled
        self.tty = sys.stderr.isatty() if tty is None else tty
        self.label = label
        self.every_s = every_s
        self.n = 0
        self.total: int | None = None
        self.extra = ""
        self._t0 = self._last = time.monotonic()
        self._tenth = 0
        self._shown = False

    def start(self, total: int | None) -> None:
        """The run begins (or a second pass over the same items): the count starts again.

        Parameters
        ----------
        total : int or None
            Items expected (None or 0: unknown; then a plain line comes every 10 s).
        """
        self.total = total if total and total > 0 else None
        self.enabled, self.n, self._tenth, self._shown = self._wanted, 0, 0, False
        self._t0 = self._last = time.monotonic()

    def step(self, result=None) -> None:
        """One more item done.

        Parameters
        ----------
        result : object, optional
            The item (a cine ``FrameResult``); not used, so this serves as a ``CineProgress``.
        """
        self.update(self.n + 1)

    def update(self, n: int, extra: str = "") -> None:
        """``n`` items done so far.

        Parameters
        ----------
        n : int
        extra : str
            Added to the line (``"2 errors"``).
        """
        self.n, self.extra = n, extra
        if not self.enabled:
            return
        now = time.monotonic()
        if self.tty:
            if now - self._last >= self.every_s:
                self._last = now
                self._write("\r" + self._text(now).ljust(72))
        elif self.total:
            tenth = min(10, (10 * self.n) // self.total)
            if tenth > self._tenth:
                self._tenth = tenth
                self._write(self._text(now) + "\n")
        elif now - self._last >= 10.0:  # unknown length: a line every 10 s
            self._last = now
            self._write(self._text(now) + "\n")

    def done(self) -> None:
        """The items end (the line is finished; nothing more is drawn)."""
        if self.enabled and self.tty and self._shown:
            self._write("\r" + self._text(time.monotonic()).ljust(72) + "\n")
        self.enabled = False

    def _text(self, now: float) -> str:
        el = max(now - self._t0, 1e-9)
        rate = self.n / el
        if self.total:
            left = max(self.total - self.n, 0) / rate if rate > 0 else math.inf
            text = (f"{self.label}{self.n}/{self.total} {self.unit} ({100 * self.n // self.total} %)  "
                    f"{rate:.3g} {self.unit}/s  {clock(left)} left")
        else:
            text = f"{self.label}{self.n} {self.unit}  {rate:.3g} {self.unit}/s"
        return text + (f"  {self.extra}" if self.extra else "")

    def _write(self, text: str) -> None:
        sys.stderr.write(text)
        sys.stderr.flush()
        self._shown = True
