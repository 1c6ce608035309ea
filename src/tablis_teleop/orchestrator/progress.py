"""A run's progress on its own clock: sim seconds done of the duration, RTF and ETA.

On a terminal it is a rich progress bar that the log lines scroll above; when
the output is piped (CI, tests, ``| tee``) it is one plain line every
``plain_period_s`` of wall time. Lockstep runs count sim time, wall-clock runs
wall time; RTF is sim time gained per wall second since the graph was ready.
"""

from __future__ import annotations

from typing import IO

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn
from rich.text import Text


def eta_s(done_s: float, total_s: float, wall_s: float) -> float | None:
    """Wall seconds left at the rate so far; None before any progress."""
    if done_s <= 0.0 or wall_s <= 0.0:
        return None
    return max(0.0, total_s - done_s) * wall_s / done_s


def describe(done_s: float, total_s: float | None, wall_s: float, clock: str) -> str:
    """``sim 2.0 / 6.0 s, RTF 0.15, ETA 27 s``; no total: no ETA; wall clock: no RTF."""
    parts = [
        f"{clock} {done_s:.1f} s" if total_s is None else f"{clock} {done_s:.1f} / {total_s:g} s"
    ]
    if clock == "sim":
        parts.append(f"RTF {done_s / wall_s if wall_s > 0.0 else 0.0:.2f}")
    if total_s is not None:
        eta = eta_s(done_s, total_s, wall_s)
        parts.append("ETA ?" if eta is None else f"ETA {eta:.0f} s")
    return ", ".join(parts)


class RunProgress:
    """See module docstring. ``print`` writes a log line without breaking the bar."""

    def __init__(self, stream: IO[str], total_s: float | None, clock: str,
                 plain_period_s: float = 10.0) -> None:  # fmt: skip
        self.stream = stream
        self.total_s = total_s
        self.clock = clock
        self.plain_period_s = plain_period_s
        self._last_plain_s = 0.0  # the first plain line after one period
        self._bar: Progress | None = None
        if stream.isatty():
            self._bar = Progress(
                TextColumn("[bold]{task.description}"), BarColumn(),
                TextColumn("{task.fields[status]}"),
                console=Console(file=stream), transient=False,
            )  # fmt: skip
            self._task = self._bar.add_task(
                "run", total=total_s or None, status=describe(0.0, total_s, 0.0, clock)
            )
            self._bar.start()

    def update(self, done_s: float, wall_s: float) -> str | None:
        """Show ``done_s`` after ``wall_s``; returns the plain line when one is due."""
        status = describe(done_s, self.total_s, wall_s, self.clock)
        if self._bar is not None:
            self._bar.update(self._task, completed=done_s, status=status)
            return None
        if wall_s - self._last_plain_s >= self.plain_period_s:
            self._last_plain_s = wall_s
            return status
        return None

    def print(self, text: str) -> bool:
        """Print ``text`` above the bar; False when there is no bar (print it yourself)."""
        if self._bar is None:
            return False
        self._bar.console.print(Text.from_ansi(text), highlight=False, soft_wrap=True)
        return True

    def stop(self) -> None:
        """Leave the bar's last state on the terminal."""
        if self._bar is not None:
            self._bar.stop()
            self._bar = None
