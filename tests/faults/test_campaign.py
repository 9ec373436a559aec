"""The fault campaign's CI profile through the real graph: one fault of each class.

``scripts/faults.sh --profile ci`` is the same runs; the whole campaign (``--profile full``)
and its table are docs/reliability.md. Each run starts run.sh's graph on a domain of its own;
the network run needs root for the namespaces (skipped without).
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from tests.graph.harness import isolated_env
from uv_control_nodes.core.faults import Run, campaign
from uv_control_nodes.nodes.fault_campaign import Campaign

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _netns_missing() -> str:
    if os.geteuid() != 0:
        return "needs root (network namespaces)"
    if shutil.which("ip") is None or shutil.which("nft") is None:
        return "no ip or nft"
    probe = subprocess.run(["ip", "netns", "list"], capture_output=True, check=False)
    return "" if probe.returncode == 0 else "ip netns does not work here"


@pytest.mark.parametrize("run", campaign("ci"), ids=lambda r: r.name)
def test_ci_fault(run: Run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every fault of the run handled: no thrust out of limits or NaN, the expected fallback
    with its reason in time, the thrusters stopped where they must be, the mode accepted again,
    no traceback, no node lost, nothing missing from the bag."""
    if run.two_hosts and _netns_missing():
        pytest.skip(_netns_missing())
    env = isolated_env()
    monkeypatch.setenv("UV_FAULTS_DOMAIN", env["ROS_DOMAIN_ID"])
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.delenv("UV_FAULTS_NETNS", raising=False)
    verdicts = Campaign(tmp_path).run(run)
    assert [v.fault for v in verdicts] == list(run.faults)
    for v in verdicts:
        print(f"{v.fault.name}: {v.seen}")
    leaked = {v.fault.name: v.leaks for v in verdicts if not v.handled}
    assert not leaked, leaked
