"""ROS domain ids reserved across processes, so that two graphs on one machine never meet.

The graph tests, the fault campaign and any tool that starts a graph of its own take a domain
with :func:`next_domain`: a lock file per id under ``$TMPDIR/uv-sim-test-domains``, holding the
owner's pid. A lock whose process is gone is taken over; locks are released at exit.
"""

from __future__ import annotations

import atexit
import itertools
import os
import random
from pathlib import Path

__all__ = ["LOCKS", "next_domain", "release_domain", "release_domains"]

LOCKS = Path(os.environ.get("TMPDIR", "/tmp")) / "uv-sim-test-domains"
FIRST, COUNT = 20, 210
"""Ids 20-229: valid for Fast DDS (its port arithmetic allows up to 232) and clear of the
low ids a user's own graph is likely on."""

_domains = itertools.count(random.SystemRandom().randrange(COUNT))
_held: list[Path] = []


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _reserve(domain: int) -> bool:
    LOCKS.mkdir(parents=True, exist_ok=True)
    lock = LOCKS / f"{domain}.lock"
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                owner = int(lock.read_text() or "0")
            except (OSError, ValueError):
                owner = 0
            if owner == os.getpid() or (owner and _pid_alive(owner)):
                return False
            lock.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as out:
            out.write(str(os.getpid()))
        _held.append(lock)
        return True
    return False


def next_domain() -> int:
    """A domain id that no other graph on this machine uses (reserved until this process ends).

    Raises:
        RuntimeError: all of them are taken.
    """
    for _ in range(COUNT):
        domain = FIRST + next(_domains) % COUNT
        if _reserve(domain):
            return domain
    raise RuntimeError(f"no free ROS domain id: all {COUNT} are locked in {LOCKS}")


def release_domain(domain: int) -> None:
    """Give back one of this process's domains, once its graph has stopped.

    A test session starts more graphs than there are ids.
    """
    lock = LOCKS / f"{domain}.lock"
    if lock in _held:
        _held.remove(lock)
        lock.unlink(missing_ok=True)


@atexit.register
def release_domains() -> None:
    """Remove this process's locks (at exit)."""
    for lock in _held:
        lock.unlink(missing_ok=True)
    _held.clear()
