"""The progress of a long run: one line for run.sh to show (in place on a terminal).

The simulator rewrites a small file (``progress_path``) a few times per wall second with the
fraction done and the line to show; run.sh shows the line in place on a terminal, and in a log
or a pipe prints it at every tenth of the run.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

__all__ = ["ProgressFile", "Snapshot", "format_line"]


@dataclass(frozen=True)
class Snapshot:
    """Where a run is.

    Args:
        t: s of sim time now.
        duration: s of sim time of the run (0: until stopped).
        speed: sim seconds per wall second so far.
        pacing: ``realtime`` or ``sync``.
        mode: the supervisor's mode ("" if unknown).
        slip: s of wall time the world has slipped (realtime).
        slowest: the participant the world waited for last (sync; "" if none).
        rounds: sync rounds so far.
    """

    t: float
    duration: float
    speed: float
    pacing: str
    mode: str = ""
    slip: float = 0.0
    slowest: str = ""
    rounds: int = 0

    @property
    def fraction(self) -> float:
        """Of the duration done, in [0, 1] (0 for a run without a duration)."""
        if self.duration <= 0.0:
            return 0.0
        return min(1.0, max(0.0, self.t / self.duration))


def format_line(s: Snapshot) -> str:
    """``t=  12.3/300.0 s (4%)  18.2x real time  sync  mode position  slowest link/up``."""
    of = f"/{s.duration:.1f} s ({s.fraction:4.0%})" if s.duration > 0.0 else " s"
    tail = (
        f"{s.rounds} rounds, waited last for {s.slowest or '-'}"
        if s.pacing == "sync"
        else f"slipped {s.slip:.2f} s"
    )
    return f"t={s.t:7.1f}{of}  {s.speed:6.1f}x real time  {s.pacing}  mode {s.mode or '-'}  {tail}"


class ProgressFile:
    """Rewrites ``path`` with ``FRACTION<TAB>LINE``, atomically: a reader never sees half.

    Args:
        path: the progress file; "" for none (then every write does nothing).
    """

    def __init__(self, path: str) -> None:
        self.path = Path(path) if path else None

    def write(self, snapshot: Snapshot) -> None:
        """The snapshot, now."""
        if self.path is None:
            return
        tmp = self.path.with_name(self.path.name + ".tmp")
        try:
            tmp.write_text(f"{snapshot.fraction:.4f}\t{format_line(snapshot)}\n")
            os.replace(tmp, self.path)
        except OSError:
            self.path = None  # the run's directory went away: stop trying
