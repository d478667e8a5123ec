import math

import numpy as np
import pytest

from fracpd_ros.core import (
    PAPER_TRAJECTORY,
    TABLE3_GAINS,
    ControllerConfig,
    CoreError,
    Law,
    simulate_discrete,
)
from fracpd_ros.loop.controller_state import (
    STATE_FIELDS,
    Dimension,
    StateField,
    column_joint,
    column_name,
    layout,
    parse_layout,
    row,
    simulation_row,
    state_rows,
)
from fracpd_ros.loop.joint_control import ControllerBank
from fracpd_ros.loop.trajectory import SetPointState


def test_the_layout_follows_the_multiarray_convention_and_parses_back() -> None:
    dims = layout(("a", "b"))
    assert dims == (
        Dimension("a,b", 2, 2 * len(STATE_FIELDS)),
        Dimension(",".join(STATE_FIELDS), len(STATE_FIELDS), len(STATE_FIELDS)),
    )
    assert parse_layout(dims) == (("a", "b"), STATE_FIELDS)
    # A label that does not list its dimension's entries is not a labelled layout.
    assert parse_layout((Dimension("a", 2, 4), dims[1])) is None
    assert parse_layout(dims[:1]) is None


def test_column_names_split_back_into_their_joint() -> None:
    name = column_name("arm.joint_1", StateField.ERROR)
    assert name == "arm.joint_1.error"
    assert column_joint(name) == "arm.joint_1"


def test_a_row_names_its_fields_and_refuses_others() -> None:
    values = row({"error": 0.5, "live": 1.0})
    assert values[STATE_FIELDS.index(StateField.ERROR)] == 0.5
    assert sum(math.isnan(v) for v in values) == len(STATE_FIELDS) - 2
    with pytest.raises(CoreError, match=r"\['errors'\] are not controller-state fields"):
        row({"errors": 0.5})


def test_the_node_s_rows_put_each_value_under_its_field() -> None:
    # state_rows builds rows positionally (it runs every sample): it must agree with row().
    config = ControllerConfig(TABLE3_GAINS[Law.PDD_HALF], friction_kf=1.45e-3)
    bank = ControllerBank(("a", "b"), config)
    position, velocity = np.array([0.1, 0.2]), np.array([1.0, 2.0])
    setpoint = SetPointState(np.array([0.5, 0.7]), np.array([3.0, 4.0]), np.zeros(2), np.ones(2))
    output = bank.update(setpoint.position, setpoint.velocity, position, velocity, np.ones(2, bool))
    data = state_rows(
        np.array([6_000_000, 6_000_000]),
        position,
        velocity,
        setpoint,
        output,
        sample=7,
        missed_deadlines=2,
    )
    width = len(STATE_FIELDS)
    for i, out in enumerate(output.outputs):
        expected = row(
            {
                StateField.STAMP: 0.006,
                StateField.SAMPLE: 7,
                StateField.TRAJECTORY_TIME: 1.0,
                StateField.POSITION_REF: setpoint.position[i],
                StateField.VELOCITY_REF: setpoint.velocity[i],
                StateField.POSITION: position[i],
                StateField.VELOCITY: velocity[i],
                StateField.ERROR: out.error,
                StateField.PROPORTIONAL: out.proportional,
                StateField.DERIVATIVE: out.derivative,
                StateField.FRACTIONAL: out.fractional,
                StateField.FRICTION: out.friction,
                StateField.TRANSFER: out.transfer,
                StateField.UNSATURATED: out.unsaturated,
                StateField.EFFORT: out.effort,
                StateField.SATURATED: float(out.saturated),
                StateField.LIVE: 1.0,
                StateField.MISSED_DEADLINES: 2,
            }
        )
        assert data[i * width : (i + 1) * width] == expected


def test_a_simulation_row_is_the_dts_sample() -> None:
    config = ControllerConfig(TABLE3_GAINS[Law.PD], friction_kf=1.45e-3)
    result = simulate_discrete(config, PAPER_TRAJECTORY, 1.5)
    values = dict(zip(STATE_FIELDS, simulation_row(result, 100, sample=105), strict=True))
    assert values[StateField.TRAJECTORY_TIME] == pytest.approx(0.6)
    assert values[StateField.ERROR] == result.error[100]
    assert values[StateField.EFFORT] == result.command[100]
    assert (values[StateField.SAMPLE], values[StateField.LIVE]) == (105.0, 1.0)
    assert math.isnan(values[StateField.PROPORTIONAL])
