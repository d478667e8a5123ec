import pytest

from fracpd_ros.bringup import controller_values
from fracpd_ros.core import Law
from fracpd_ros.loop.parameters import CommandType, Mode, controller_settings
from fracpd_ros.paper import reference


@pytest.mark.parametrize("law", list(Law))
def test_each_run_gets_the_table_3_gains_and_the_mode_s_command_form(law: Law) -> None:
    lockstep = controller_settings(controller_values(law, Mode.LOCKSTEP))
    realtime = controller_settings(controller_values(law, Mode.REALTIME))
    assert lockstep.config == realtime.config
    assert lockstep.config.gains == reference.TABLE3_GAINS[law]
    assert lockstep.command_type is CommandType.JOINT_STATE
    assert realtime.command_type is CommandType.FLOAT64_MULTI_ARRAY
