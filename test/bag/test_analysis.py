from __future__ import annotations

import json
from typing import TYPE_CHECKING

import numpy as np
import pytest

from fracpd_ros.bag import BagError, BagWriter
from fracpd_ros.bag.analysis import analyze_bag
from fracpd_ros.bag.analyze_cli import main
from fracpd_ros.core import Law, simulate_discrete, tracking_metrics
from fracpd_ros.paper.reference import TABLE4_KEYS
from fracpd_ros.paper.tables import paper_dts_config, paper_trajectory, trajectory_gains

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from fracpd_ros.core import SimulationResult

    RunBag = Callable[..., SimulationResult]

LAWS = ("pd", "pd_mu", "pdd_half")


def table4_dts(law: str) -> dict[str, float]:
    """fracpd-paper's Table 4 DTS row of ``law`` (1.5 s run)."""
    config = paper_dts_config(trajectory_gains()[law])
    return tracking_metrics(simulate_discrete(config, paper_trajectory(), 1.5)).as_dict()


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize(
    ("trajectory", "source"),
    [
        ("topic", "/fracpd_controller/joint_trajectory (last time_from_start)"),
        ("parameters", "/fracpd_trajectory parameters"),
    ],
)
def test_a_recorded_dts_run_gives_the_paper_dts_metrics(
    tmp_path: Path, run_bag: RunBag, law: str, trajectory: str, source: str
) -> None:
    run_bag(tmp_path / "bag", law, 2.0, trajectory)  # recorded past the 1.5 s run
    run = analyze_bag(tmp_path / "bag")
    expected = table4_dts(law)
    got = run.metrics.as_dict()
    assert got.keys() == expected.keys()
    np.testing.assert_allclose(list(got.values()), list(expected.values()), rtol=1e-12)
    assert run.law is Law(law)
    assert run.joint == "axis"
    assert (run.motion_end_s, run.run_end_s, run.motion_source) == (1.0, 1.5, source)
    np.testing.assert_allclose(run.phases, (0.2, 0.8))
    assert run.time_s[0] == 0.0
    assert run.time_s[-1] == pytest.approx(1.5)


def test_the_label_names_the_law_and_its_gains(tmp_path: Path, run_bag: RunBag) -> None:
    run_bag(tmp_path / "bag", "pdd_half", 1.5)
    assert analyze_bag(tmp_path / "bag").label == "PDD^1/2  Kp=0.25 Kd=0.03527 Khd=0.1272"


def test_without_trajectory_t_fin_comes_from_the_setpoint(tmp_path: Path, run_bag: RunBag) -> None:
    run_bag(tmp_path / "bag", "pd", 1.5, "none")
    run = analyze_bag(tmp_path / "bag")
    # The last moving sample is 0.996 s: the same e_mean samples as t_fin = 1 s.
    assert run.motion_end_s == pytest.approx(0.996)
    assert run.metrics.e_mean == pytest.approx(table4_dts("pd")["e_mean"], rel=1e-12)
    assert run.phases == ()
    given = analyze_bag(tmp_path / "bag", motion_end_s=1.0, settle_s=0.4)
    assert (given.motion_source, given.run_end_s) == ("given", 1.4)
    assert given.time_s[-1] <= 1.4 + 1e-9


def test_a_recording_cut_before_the_run_ends_is_an_error(tmp_path: Path, run_bag: RunBag) -> None:
    run_bag(tmp_path / "bag", "pd", 1.2)
    with pytest.raises(BagError, match=r"recording ends at τ = 1\.2 s, before the run's end"):
        analyze_bag(tmp_path / "bag")


def test_states_lost_or_a_late_start_are_errors(tmp_path: Path, run_bag: RunBag) -> None:
    run_bag(tmp_path / "lost", "pd", 1.5, lost=range(100, 103))
    with pytest.raises(BagError, match=r"3 controller states of the run are missing"):
        analyze_bag(tmp_path / "lost")
    run_bag(tmp_path / "late", "pd", 1.5, lost=range(10))
    with pytest.raises(BagError, match=r"first recorded sample is at τ = 0\.06 s, not at its"):
        analyze_bag(tmp_path / "late")
    run_bag(tmp_path / "first", "pd", 1.5, lost=range(1))  # only the run's first state
    with pytest.raises(BagError, match=r"τ = 0\.006 s, not at its start \(τ = 0\)"):
        analyze_bag(tmp_path / "first")
    # The end of the run lost, the recording going on after it (as a stalled recorder
    # once gave in CI): no gap inside the window, but the window is not covered.
    run_bag(tmp_path / "tail", "pd", 2.0, lost=range(154, 251))
    with pytest.raises(BagError, match=r"97 controller states of the run are missing"):
        analyze_bag(tmp_path / "tail")
    # States lost only after the run are not the run's.
    run_bag(tmp_path / "after", "pd", 2.0, lost=range(251, 260))
    assert analyze_bag(tmp_path / "after").time_s.size == 251


def test_a_repeated_state_does_not_hide_a_lost_one(tmp_path: Path, run_bag: RunBag) -> None:
    # One row twice and another missing: the counter steps sum to the right total,
    # yet the run is not what the controller did.
    run_bag(tmp_path / "both", "pd", 1.5, lost=range(120, 121), repeated=range(60, 61))
    with pytest.raises(BagError, match=r"1 controller states of the run are repeated"):
        analyze_bag(tmp_path / "both")


def test_samples_held_by_the_watchdog_are_an_error(tmp_path: Path, run_bag: RunBag) -> None:
    run_bag(tmp_path / "held", "pd", 1.5, held=range(30, 34))
    with pytest.raises(BagError, match=r"the watchdog held axis at zero effort for 4 of 251"):
        analyze_bag(tmp_path / "held")


def test_a_bag_without_controller_state_is_an_error(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bag") as writer:
        writer.add_topic("/joint_states", "sensor_msgs/msg/JointState")
    with pytest.raises(BagError, match=r"no topic /fracpd_controller/controller_state"):
        analyze_bag(tmp_path / "bag")


def test_cli_writes_json_plots_and_csv(
    tmp_path: Path, run_bag: RunBag, capsys: pytest.CaptureFixture[str]
) -> None:
    bags = [tmp_path / "runs" / law for law in LAWS]
    for law, bag in zip(LAWS, bags, strict=True):
        run_bag(bag, law, 1.6)
    out = tmp_path / "out"
    argv = [str(b) for b in bags]
    argv += ["--json", str(tmp_path / "t4.json"), "--plots", str(out), "--csv", str(out / "csv")]
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "PD^mu  Kp=0.25 Kfd=0.1049 mu=0.8" in printed
    assert "t_fin = 1 s from /fracpd_controller/joint_trajectory" in printed
    table = json.loads((tmp_path / "t4.json").read_text())
    assert list(table["table4"]) == list(LAWS)
    for law in LAWS:
        row = table["table4"][law]
        assert tuple(row) == TABLE4_KEYS
        np.testing.assert_allclose(list(row.values()), list(table4_dts(law).values()), rtol=1e-12)
        assert table["runs"][law]["law"] == law
    assert sorted(p.name for p in out.glob("*.png")) == [
        "acceleration.png",
        "deceleration.png",
        "runs.png",
    ]
    csv = np.loadtxt(out / "csv" / "pd.csv", delimiter=",", skiprows=1)
    assert csv.shape == (251, 5)  # 0 .. 1.5 s at 6 ms
    header = (out / "csv" / "pd.csv").read_text().splitlines()[0]
    assert header == "time_s,position_ref_rad,position_rad,error_rad,effort_nm"


def test_cli_reports_a_bad_bag_and_analyses_the_others(
    tmp_path: Path, run_bag: RunBag, capsys: pytest.CaptureFixture[str]
) -> None:
    run_bag(tmp_path / "good", "pd", 1.5)
    (tmp_path / "bad").mkdir()
    assert main([str(tmp_path / "good"), str(tmp_path / "bad")]) == 1
    captured = capsys.readouterr()
    assert "PD  Kp=0.25 Kd=0.03236" in captured.out
    assert "bad: expected one .mcap or .db3 storage file, found none" in captured.err
    assert main([str(tmp_path / "good"), "--plots", str(tmp_path / "good" / "good.mcap")]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--t-fin", "nan"], "--t-fin nan: must be a finite time >= 0 s"),
        (["--t-fin", "-1"], "--t-fin -1: must be a finite time >= 0 s"),
        (["--settle", "-0.5"], "--settle -0.5: must be a finite time >= 0 s"),
    ],
)
def test_bad_times_are_refused_naming_the_flag_before_any_bag_is_read(
    argv: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([str(tmp_path / "no_such_bag"), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert "no_such_bag" not in err
