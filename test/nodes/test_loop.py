"""The loop through ROS (fracpd-bringup): lockstep equals the core's DTS; real time is close.

fracpd-bringup reports every run from the bag it recorded, through the bag
analysis that fracpd-analyze runs.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from fracpd_ros.bag.analysis import analyze_bag
from fracpd_ros.core import (
    ControllerConfig,
    Law,
    RotorParameters,
    TrapezoidalProfile,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.paper import reference

KEYS = reference.TABLE4_KEYS
TIMEOUT_S = 300
LOCKSTEP_RTOL = 1e-12
"""Lockstep through ROS against the DTS: the same arithmetic, but for the set-point, which the
controller interpolates from the trajectory's points (cubic Hermite) where the DTS evaluates
the trapezoid's polynomial: 1e-14 relative seen."""


def dts(law: Law) -> dict[str, float]:
    """The core's DTS: Table 3 gains, Ts = 6 ms, n = 6, K_f compensation, 3.4 N·m limit."""
    config = ControllerConfig(
        reference.TABLE3_GAINS[law],
        sample_time_s=0.006,
        memory=6,
        friction_kf=1.45e-3,
        effort_limit=3.4,
    )
    result = simulate_discrete(config, TrapezoidalProfile(0.2, 1.0, 80.0), 1.5, RotorParameters())
    return tracking_metrics(result).as_dict()


OVERLOADED = "the watchdog held"
"""The bag analysis's refusal of a run whose joint states came late."""


def bringup(
    tmp_path: Path, domain_id: int, *args: str
) -> dict[str, dict[str, dict[str, float]]] | None:
    """The run's JSON record; None if the watchdog held the joint (an overloaded machine)."""
    found = shutil.which("fracpd-bringup", path=str(Path(sys.executable).parent))
    assert found is not None, "fracpd-bringup is not installed (make venv)"
    out = tmp_path / "run.json"
    done = subprocess.run(
        [found, "--json", str(out), "--domain-id", str(domain_id), *args],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        check=False,
    )
    if done.returncode == 1 and OVERLOADED in done.stderr:
        return None
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}"
    assert "paper DTS" in done.stdout  # the Table-4-style comparison is printed
    record: dict[str, dict[str, dict[str, float]]] = json.loads(out.read_text())
    return record


REALTIME_ATTEMPTS = 3
MAX_MISSED_SHARE = 0.01


def realtime_run(
    tmp_path: Path, domain_id: int, law: Law
) -> dict[str, dict[str, dict[str, float]]]:
    """A real-time run of ``law`` that kept (> 99 % of) its deadlines.

    A shared VM stalls a process now and then (a 70 ms gap was seen once in ~10
    runs): the loop then misses deadlines and says so, or the watchdog holds the
    joint and the run is refused. Such a run is repeated, up to
    ``REALTIME_ATTEMPTS`` times; the test fails if none kept its deadlines.
    """
    seen = []
    for _ in range(REALTIME_ATTEMPTS):
        record = bringup(tmp_path, domain_id, "--mode", "realtime", "--law", law.value)
        if record is None:
            seen.append("refused: the watchdog held the joint")
            continue
        timing = record["timing"][law]
        if timing["missed_deadlines"] <= MAX_MISSED_SHARE * timing["samples"]:
            return record
        seen.append(f"{timing['missed_deadlines']} of {timing['samples']} deadlines missed")
    pytest.fail(f"no real-time run of {law.value} kept its deadlines: {'; '.join(seen)}")


def test_lockstep_through_ros_equals_the_core_dts_for_each_law(
    tmp_path: Path, domain_id: int
) -> None:
    record = bringup(tmp_path, domain_id, "--mode", "lockstep", "--bag", str(tmp_path / "bags"))
    assert record is not None, "the watchdog held the joint in a lockstep run"
    for law in Law:
        expected = dts(law)
        assert_allclose(
            [record["ROS"][law][k] for k in KEYS], [expected[k] for k in KEYS], rtol=LOCKSTEP_RTOL
        )
        assert record["timing"][law]["samples"] == 251
        assert record["timing"][law]["missed_deadlines"] == 0
        # The kept bag analyses, as fracpd-analyze does, to the same numbers.
        run = analyze_bag(tmp_path / "bags" / law)
        assert run.law is law
        assert run.metrics.as_dict() == record["ROS"][law]
    # Sanity: the ordering of the paper holds (PDD^1/2 tracks best, PD worst).
    e_max = {law: record["ROS"][law]["e_max"] for law in Law}
    assert e_max[Law.PDD_HALF] < e_max[Law.PD_MU] < 0.5 * e_max[Law.PD]


@pytest.mark.parametrize("law", list(Law))
def test_real_time_at_6_ms_tracks_like_the_dts(tmp_path: Path, domain_id: int, law: Law) -> None:
    record = realtime_run(tmp_path, domain_id, law)
    assert_allclose(record["ROS"][law]["e_max"], dts(law)["e_max"], rtol=0.10)
    timing = record["timing"][law]
    assert 245 <= timing["samples"] <= 252  # ticks jitter around k·Ts
    assert timing["real_time_factor"] == pytest.approx(1.0, rel=0.1)
