"""The loop through ROS (fracpd-bringup): lockstep equals the core's DTS; real time is close.

A real-time run recorded into a bag analyses to the loop's own metrics.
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
    Gains,
    Law,
    RotorParameters,
    TrapezoidalProfile,
    simulate_discrete,
    tracking_metrics,
)
from fracpd_ros.paper import reference

KEYS = ("e_max", "e_mean", "m_max", "e_s")
TIMEOUT_S = 300


def table3_gains(law: str) -> Gains:
    g = {k.lower(): v for k, v in reference.TABLE3_GAINS[law].items()}
    if law == "pd":
        return Gains.pd(g["kp"], g["kd"])
    if law == "pd_mu":
        return Gains.pd_mu(g["kp"], g["kfd"], g["mu"])
    return Gains.pdd_half(g["kp"], g["kd"], g["khd"])


def dts(law: str) -> dict[str, float]:
    """The core's DTS: Table 3 gains, Ts = 6 ms, n = 6, K_f compensation, 3.4 N·m limit."""
    config = ControllerConfig(
        table3_gains(law), sample_time_s=0.006, memory=6, friction_kf=1.45e-3, effort_limit=3.4
    )
    result = simulate_discrete(config, TrapezoidalProfile(0.2, 1.0, 80.0), 1.5, RotorParameters())
    return tracking_metrics(result).as_dict()


OVERLOADED = "is the machine overloaded?"
"""fracpd-bringup's refusal of a real-time run whose joint states came late (watchdog)."""


def bringup(
    tmp_path: Path, domain_id: int, *args: str
) -> dict[str, dict[str, dict[str, float]]] | None:
    """The run's JSON record; None if fracpd-bringup refused it as overloaded."""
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
    tmp_path: Path, domain_id: int, law: str, *args: str
) -> tuple[dict[str, dict[str, dict[str, float]]], int]:
    """A real-time run of ``law`` that kept its deadlines, and its attempt number (0, 1, …).

    A shared VM stalls a process now and then (a 70 ms gap was seen once in ~10
    runs): the loop then misses deadlines and says so, or the watchdog holds the
    joint and fracpd-bringup refuses the run. Such a run is repeated; the claims
    are for a run that kept (> 99 % of) its deadlines. ``{attempt}`` in ``args``
    is replaced by the attempt number (a bag directory must be new).
    """
    found = None
    for attempt in range(REALTIME_ATTEMPTS):
        argv = [a.replace("{attempt}", str(attempt)) for a in args]
        record = bringup(tmp_path, domain_id, "--mode", "realtime", "--law", law, *argv)
        if record is None:
            continue
        found = record, attempt
        timing = record["timing"][law]
        if timing["missed_deadlines"] <= MAX_MISSED_SHARE * timing["samples"]:
            break
    assert found is not None, f"{REALTIME_ATTEMPTS} real-time runs refused as overloaded"
    return found


def test_lockstep_through_ros_equals_the_core_dts_for_each_law(
    tmp_path: Path, domain_id: int
) -> None:
    record = bringup(tmp_path, domain_id, "--mode", "lockstep")
    assert record is not None, "fracpd-bringup refused the lockstep run as overloaded"
    for law in reference.LAWS:
        expected = dts(law)
        assert_allclose(
            [record["ROS"][law][k] for k in KEYS], [expected[k] for k in KEYS], rtol=0.01
        )
        assert record["timing"][law]["samples"] == 251
        assert record["timing"][law]["missed_deadlines"] == 0
    # Sanity: the ordering of the paper holds (PDD^1/2 tracks best, PD worst).
    e_max = {law: record["ROS"][law]["e_max"] for law in reference.LAWS}
    assert e_max["pdd_half"] < e_max["pd_mu"] < 0.5 * e_max["pd"]


@pytest.mark.parametrize("law", reference.LAWS)
def test_real_time_at_6_ms_tracks_like_the_dts(tmp_path: Path, domain_id: int, law: str) -> None:
    record, _ = realtime_run(tmp_path, domain_id, law)
    assert_allclose(record["ROS"][law]["e_max"], dts(law)["e_max"], rtol=0.10)
    timing = record["timing"][law]
    assert isinstance(timing["missed_deadlines"], int)
    assert timing["missed_deadlines"] >= 0
    assert timing["real_time_factor"] == pytest.approx(1.0, rel=0.1)


def test_a_real_time_bag_gives_the_loop_s_own_metrics(tmp_path: Path, domain_id: int) -> None:
    # Whatever the timing of the run, the bag holds the controller states the
    # monitor saw, so fracpd-analyze of it equals fracpd-bringup's own record.
    record, attempt = realtime_run(
        tmp_path, domain_id, "pd", "--bag", f"{tmp_path}/bags{{attempt}}"
    )
    run = analyze_bag(tmp_path / f"bags{attempt}" / "pd")
    assert run.law is Law.PD
    assert run.time_s.size == record["timing"]["pd"]["samples"]
    assert_allclose(
        [run.metrics.as_dict()[k] for k in KEYS], [record["ROS"]["pd"][k] for k in KEYS], rtol=1e-3
    )
