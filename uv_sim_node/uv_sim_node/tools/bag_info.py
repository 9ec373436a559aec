"""``bag_info``: summarise a bag (topics, types, counts, duration in sim time), or recover one.

    bag_info BAG                 the summary, as `ros2 bag info` lays it out
    bag_info BAG --json          the same as JSON
    bag_info BAG --recover OUT   rebuild a closed bag OUT from a killed recording's chunks

Exit codes: 0 printed; 1 the bag is missing, unfinished (no metadata.yaml: a recorder killed
with SIGKILL; try --recover) or corrupt, with one line saying which; 2 a bad argument.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from uv_sim_node.core.bags import BagError, BagSummary, format_summary, recover, summarize


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="bag_info", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("bag", type=Path, help="the bag directory (or its .mcap file)")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--recover", type=Path, metavar="OUT", help="rebuild a closed bag from a killed one"
    )
    return parser


def summary_dict(summary: BagSummary) -> dict[str, object]:
    """The summary as plain JSON-able data (times in s of sim time)."""
    return {
        "path": str(summary.path),
        "storage": summary.storage,
        "files": list(summary.files),
        "size_bytes": summary.size_bytes,
        "message_count": summary.message_count,
        "start": summary.start,
        "end": summary.end,
        "duration": summary.duration,
        "topics": [{"name": t.name, "type": t.msgtype, "count": t.count} for t in summary.topics],
        "custom_data": dict(summary.custom_data),
    }


def main(argv: list[str] | None = None) -> int:
    """Print the summary (or recover); errors are one line and exit code 1."""
    args = _parser().parse_args(argv)
    try:
        if args.recover is not None:
            found = recover(args.bag, args.recover)
            print(
                f"recovered {found.messages} messages from {found.complete_chunks} complete "
                f"chunk(s) of {args.bag} into {args.recover}; {found.truncated_bytes} bytes "
                f"of an unfinished chunk dropped"
            )
            summary = summarize(args.recover)
        else:
            summary = summarize(args.bag)
    except BagError as exc:
        print(f"bag_info: error: {exc}", file=sys.stderr)
        return 1
    try:
        print(json.dumps(summary_dict(summary), indent=2) if args.json else format_summary(summary))
    except BrokenPipeError:  # `bag_info BAG | head`: the reader has what it wanted
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115  (silences the flush at exit)
    return 0


if __name__ == "__main__":
    sys.exit(main())
