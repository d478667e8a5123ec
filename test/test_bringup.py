import numpy as np
import pytest

from fracpd_ros import bringup
from fracpd_ros.bringup import BringupError, MonitorRecord
from fracpd_ros.core import TrapezoidalProfile
from fracpd_ros.core.parameters import CommandType, Mode, controller_settings
from fracpd_ros.nodes.controller_node import STATE_FIELDS
from fracpd_ros.paper import reference


def test_the_nodes_stay_on_this_machine_unless_widened(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROS_LOCALHOST_ONLY", "0")
    monkeypatch.setenv("ROS_STATIC_PEERS", "10.0.0.7")
    env = bringup.child_environment(17, "LOCALHOST")
    assert (env["ROS_DOMAIN_ID"], env["ROS_AUTOMATIC_DISCOVERY_RANGE"]) == ("17", "LOCALHOST")
    assert env["ROS_STATIC_PEERS"] == ""
    assert "ROS_LOCALHOST_ONLY" not in env
    wide = bringup.child_environment(17, "SUBNET")
    assert (wide["ROS_AUTOMATIC_DISCOVERY_RANGE"], wide["ROS_STATIC_PEERS"]) == (
        "SUBNET",
        "10.0.0.7",
    )


@pytest.mark.parametrize(
    ("value", "text"),
    [
        (1e-05, "1.0e-05"),
        (1e20, "1.0e+20"),
        (0.25, "0.25"),
        (3.236e-2, "0.03236"),
        (6, "6"),
        (True, "true"),
        ("pd", '"pd"'),
        (("a", "b"), '["a", "b"]'),
    ],
)
def test_parameter_values_are_written_as_yaml_1_1_scalars(value: object, text: str) -> None:
    assert bringup._yaml_scalar(value) == text  # type: ignore[arg-type]  # noqa: SLF001


@pytest.mark.parametrize("law", reference.LAWS)
def test_each_run_gets_the_table_3_gains_and_the_mode_s_command_form(law: str) -> None:
    lockstep = controller_settings(bringup.controller_values(law, Mode.LOCKSTEP))
    realtime = controller_settings(bringup.controller_values(law, Mode.REALTIME))
    assert lockstep.config == realtime.config
    gains = lockstep.config.gains
    assert gains.law.value == law
    for name, printed in reference.TABLE3_GAINS[law].items():
        assert getattr(gains, name.lower()) == printed
    assert lockstep.command_type is CommandType.JOINT_STATE
    assert realtime.command_type is CommandType.FLOAT64_MULTI_ARRAY


def _record(samples: list[float], live: float = 1.0) -> MonitorRecord:
    rows = []
    for k, sample in enumerate(samples):
        row = dict.fromkeys(STATE_FIELDS, 0.0)
        row.update(sample=sample, trajectory_time=k * 0.5, live=live, error=0.1 * k, effort=0.2)
        rows.append([row[f] for f in STATE_FIELDS])
    return {
        "joints": ["rotor"],
        "fields": list(STATE_FIELDS),
        "rows": {"rotor": rows},
        "received_ns": [k * 10**8 for k in range(len(samples))],
    }


def test_the_metrics_of_a_complete_record() -> None:
    run = bringup.run_metrics(
        _record([5.0, 6.0, 7.0, 8.0]), TrapezoidalProfile(0.2, 1.0, 80.0), 1.5
    )
    assert run.samples == 4
    assert run.metrics.e_max == pytest.approx(0.3)
    assert run.metrics.e_mean == pytest.approx(np.mean([0.0, 0.1, 0.2]))  # 0 <= t <= t_fin
    assert run.metrics.e_s == pytest.approx(4 * 0.04)
    assert run.real_time_factor == pytest.approx(1.5 / 0.3)


def test_a_record_with_lost_states_or_watchdog_holds_is_refused() -> None:
    profile = TrapezoidalProfile(0.2, 1.0, 80.0)
    with pytest.raises(BringupError, match="1 controller states missing"):
        bringup.run_metrics(_record([5.0, 6.0, 8.0, 9.0]), profile, 1.5)
    with pytest.raises(BringupError, match="watchdog held the joint"):
        bringup.run_metrics(_record([5.0, 6.0, 7.0, 8.0], live=0.0), profile, 1.5)
    with pytest.raises(BringupError, match=r"ends at 0.5 s of the run's 1.5 s"):
        bringup.run_metrics(_record([5.0, 6.0]), profile, 1.5)


def test_bad_options_exit_2_with_a_message(capsys: pytest.CaptureFixture[str]) -> None:
    assert bringup.main(["--alpha", "0.7"]) == 2
    assert "alpha=0.7: must be in (0, 0.5)" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_info:
        bringup.main(["--domain-id", "400"])
    assert exit_info.value.code == 2
