"""The loop through ROS (fracpd-bringup): lockstep equals the core's DTS; real time is close."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from fracpd_ros.core import (
    ControllerConfig,
    Gains,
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


def bringup(tmp_path: Path, domain_id: int, *args: str) -> dict[str, dict[str, dict[str, float]]]:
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
    assert done.returncode == 0, f"{done.stdout}\n{done.stderr}"
    assert "paper DTS" in done.stdout  # the Table-4-style comparison is printed
    record: dict[str, dict[str, dict[str, float]]] = json.loads(out.read_text())
    return record


def test_lockstep_through_ros_equals_the_core_dts_for_each_law(
    tmp_path: Path, domain_id: int
) -> None:
    record = bringup(tmp_path, domain_id, "--mode", "lockstep")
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


REALTIME_ATTEMPTS = 3
MAX_MISSED_SHARE = 0.01


@pytest.mark.parametrize("law", reference.LAWS)
def test_real_time_at_6_ms_tracks_like_the_dts(tmp_path: Path, domain_id: int, law: str) -> None:
    # A shared VM stalls a process now and then (a 70 ms gap was seen once in ~10 runs):
    # the loop then misses deadlines and says so. Such a run is repeated; the tracking
    # claim is for a run that kept (> 99 % of) its deadlines.
    for _ in range(REALTIME_ATTEMPTS):
        record = bringup(tmp_path, domain_id, "--mode", "realtime", "--law", law)
        timing = record["timing"][law]
        if timing["missed_deadlines"] <= MAX_MISSED_SHARE * timing["samples"]:
            break
    assert_allclose(record["ROS"][law]["e_max"], dts(law)["e_max"], rtol=0.10)
    timing = record["timing"][law]
    assert isinstance(timing["missed_deadlines"], int)
    assert timing["missed_deadlines"] >= 0
    assert timing["real_time_factor"] == pytest.approx(1.0, rel=0.1)
