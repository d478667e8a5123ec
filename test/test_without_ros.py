"""The layers below the nodes import and run without ROS (rclpy and the messages blocked)."""

import subprocess
import sys

import pytest

BLOCKED = (
    "rclpy",
    "std_msgs",
    "sensor_msgs",
    "trajectory_msgs",
    "rosgraph_msgs",
    "diagnostic_msgs",
)


def _run(code: str, *, block_matplotlib: bool = False) -> list[str]:
    blocked = (*BLOCKED, "matplotlib") if block_matplotlib else BLOCKED
    prelude = "import sys\n" + "".join(f"sys.modules[{name!r}] = None\n" for name in blocked)
    done = subprocess.run(
        [sys.executable, "-c", prelude + code], capture_output=True, text=True, check=True
    )
    return done.stdout.splitlines()


def test_the_core_needs_numpy_only() -> None:
    out = _run(
        "import fracpd_ros.core as core\n"
        "c = core.FractionalController(core.ControllerConfig(core.Gains.pd(0.25, 0.03)))\n"
        "print(c.update(1.0, 0.0, 0.0, 0.0).effort)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'matplotlib')"
        " and sys.modules[m] is not None))\n",
        block_matplotlib=True,
    )
    assert out == ["0.25", "[]"]


def test_the_loop_logic_runs_a_sample_without_ros() -> None:
    out = _run(
        "import numpy as np\n"
        "from fracpd_ros.loop import controller_state, health, joint_control, lockstep\n"
        "from fracpd_ros.loop import parameters, rotor_sim, trajectory\n"
        "settings = parameters.controller_settings(parameters.defaults("
        "parameters.CONTROLLER_PARAMETERS))\n"
        "bank = joint_control.ControllerBank(settings.joints, settings.config)\n"
        "out = bank.update(np.ones(1), np.zeros(1), np.zeros(1), np.zeros(1), np.ones(1, bool))\n"
        "from fracpd_ros.core import FractionalController\n"
        "alone = FractionalController(settings.config).update(1.0, 0.0, 0.0, 0.0).effort\n"
        "print(out.efforts == (alone,), alone > 0.25)\n",
        block_matplotlib=True,
    )
    assert out == ["True True"]


@pytest.mark.parametrize(
    "module",
    [
        "fracpd_ros.bag",
        "fracpd_ros.bag.analysis",
        "fracpd_ros.bag.analyze_cli",
        "fracpd_ros.bringup",
        "fracpd_ros.paper.cli",
        "fracpd_ros.tuning.tune_cli",
        "fracpd_ros.tuning.maps_cli",
        "fracpd_ros.tuning.bode_cli",
    ],
)
def test_the_tools_import_without_ros(module: str) -> None:
    assert _run(f"import {module}\nprint('ok')") == ["ok"]
