"""``python -m uv_control_nodes.tools.redesign_study``: online redesign vs the fixed design.

Prints, per operating point (at rest, turning at 45 deg/s, pitch 0 and 25 deg; RCV-150 and
MDL6), the overshoot and 2 % settling time the placed poles predict and what the nonlinear
simulation measures with online redesign and with the fixed design, with their errors in %
(see :mod:`uv_control_nodes.core.redesign_study`). ``scripts/redesign_study.sh`` runs it.
Exit code 0 when online redesign keeps every point within 15 % of the design, 1 otherwise.
"""

from __future__ import annotations

import argparse
import sys
import time

from uv_control_nodes.core.redesign_study import POINTS, TOLERANCE, format_table, study_point


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    parser = argparse.ArgumentParser(prog="redesign_study", description=__doc__.split("\n")[0])
    parser.parse_args(argv)
    rows = []
    start = time.perf_counter()
    for i, point in enumerate(POINTS, 1):
        print(f"[{i}/{len(POINTS)}] {point.label()} ...", file=sys.stderr, flush=True)
        rows.append(study_point(point))
    print(format_table(rows))
    print(f"({len(POINTS)} points, {time.perf_counter() - start:.1f} s)", file=sys.stderr)
    return 0 if all(r.within("redesign", TOLERANCE) for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
