"""console's command line without a graph: bad arguments exit 2 with one line naming the value."""

from __future__ import annotations

import pytest

from uv_control_nodes.tools.console import main, parser


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["mode", "hover"], "unknown mode 'hover'"),
        (["set", "orientation", "1", "2"], "needs 3 numbers"),
        (["set", "position", "1", "2", "nan"], "Z must be finite (got 'nan')"),
        (["set", "alvin", "ten", "1"], "RANGE must be a number (got 'ten')"),
    ],
)
def test_bad_request_exits_2_before_joining_the_graph(
    argv: list[str], named: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """A bad request is refused locally: exit 2, one line on stderr, nothing sent."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert named in err[0], err


@pytest.mark.parametrize(
    "argv",
    [[], ["fly"], ["set", "hover", "1"], ["status", "--refresh", "0"], ["mode", "manual",
     "--timeout", "-1"], ["topics", "--window", "x"]],
)  # fmt: skip
def test_argparse_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """Unknown verbs, targets and bad option values: argparse's exit code 2 and usage."""
    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    assert "usage: console" in capsys.readouterr().err


def test_negative_values_are_values_not_options() -> None:
    """``set position -5 0 10``: a negative number is a value (no option looks like one)."""
    args = parser().parse_args(["set", "position", "-5", "0", "10", "--timeout", "2"])
    assert args.values == ["-5", "0", "10"]
    assert args.timeout == 2.0


def test_unknown_vehicle_exits_2_before_joining(capsys: pytest.CaptureFixture[str]) -> None:
    """``status --vehicle nope``: one line naming the value, exit 2, no node made."""
    assert main(["status", "--vehicle", "nope", "--once", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert "--vehicle" in err[0], err
    assert "'nope'" in err[0], err
