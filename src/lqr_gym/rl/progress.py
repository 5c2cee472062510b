"""Rich progress bars of ``lqr-gym compare``: one per running unit (training steps, then evaluation) and one
over all units."""

from __future__ import annotations

from typing import Any

__all__ = ["Progress"]


class Progress:
    """Progress bars on ``console``; with ``enabled=False`` every method does nothing.

    Parameters
    ----------
    console
        A ``rich.console.Console``.
    enabled
        Draw anything at all.
    n_units, n_done
        Units in the comparison and units already finished (resumed).
    """

    def __init__(self, console: Any, *, enabled: bool, n_units: int, n_done: int) -> None:
        self.enabled = enabled
        self.console = console
        self.n_units = n_units
        self.n_done = n_done
        self._tasks: dict[str, Any] = {}

    def __enter__(self) -> Progress:
        if self.enabled:
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )
            from rich.progress import Progress as RichProgress

            self.progress = RichProgress(
                TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                TimeElapsedColumn(), TimeRemainingColumn(), console=self.console, transient=False,
            )
            self.progress.start()
            self.overall = self.progress.add_task("units", total=self.n_units, completed=self.n_done)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self.progress.stop()

    def report(self, key: str, phase: str, done: int, total: int) -> None:
        """Update the bar of unit ``key``."""
        if not self.enabled:
            return
        label = f"{key} [{phase}]"
        if key not in self._tasks:
            self._tasks[key] = self.progress.add_task(label, total=total)
        self.progress.update(self._tasks[key], description=label, completed=done, total=total)

    def finish(self, key: str, failed: bool = False) -> None:
        """Mark unit ``key`` finished."""
        if not self.enabled:
            return
        if key in self._tasks:
            self.progress.remove_task(self._tasks.pop(key))
        self.progress.advance(self.overall)
        if failed:
            self.progress.console.print(f"[red]unit {key} failed[/red]")
