import subprocess
import sys


def test_core_imports_and_runs_without_rclpy_or_messages() -> None:
    # Make any import of rclpy or a message package fail, then use the core.
    code = (
        "import sys\n"
        "for name in ('rclpy', 'std_msgs', 'sensor_msgs', 'trajectory_msgs', 'matplotlib'):\n"
        "    sys.modules[name] = None\n"
        "import fracpd_ros.core as core\n"
        "c = core.FractionalController(core.ControllerConfig(core.Gains.pd(0.25, 0.03)))\n"
        "print(c.update(1.0, 0.0, 0.0, 0.0).effort)\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'matplotlib')"
        " and sys.modules[m] is not None))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.splitlines() == ["0.25", "[]"]
