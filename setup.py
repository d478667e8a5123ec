"""Setuptools build for the ``fracpd_ros`` ament_python package.

This file is authoritative for both ``pip install`` (PEP 517, setuptools backend)
and ``colcon build`` (ament_python build type, which runs this script directly).
"""

from pathlib import Path

from setuptools import find_packages, setup

PACKAGE_NAME = "fracpd_ros"
HERE = Path(__file__).resolve().parent

# One line per executable: "<name> = <module>:<function>".  With colcon they are
# installed to lib/fracpd_ros/ (see setup.cfg) so `ros2 run fracpd_ros <name>`
# finds them; with pip they land on the environment's bin/.
CONSOLE_SCRIPTS = [
    "fracpd-paper = fracpd_ros.paper.cli:main",
    "fracpd-maps = fracpd_ros.tuning.maps_cli:main",
    "fracpd-tune = fracpd_ros.tuning.tune_cli:main",
    "fracpd-bode = fracpd_ros.tuning.bode_cli:main",
    "controller_node = fracpd_ros.nodes.controller_node:main",
    "rotor_sim_node = fracpd_ros.nodes.rotor_sim_node:main",
    "trajectory_node = fracpd_ros.nodes.trajectory_node:main",
    "loop_monitor_node = fracpd_ros.nodes.loop_monitor_node:main",
    "fracpd-bringup = fracpd_ros.bringup:main",
    "recorder_node = fracpd_ros.nodes.recorder_node:main",
    "fracpd-analyze = fracpd_ros.bag.analyze_cli:main",
]

INSTALL_REQUIRES = [
    "numpy==2.4.6",
    "matplotlib==3.11.2",
    "rosbags==0.11.9",
    "ros-jazzy-rclpy[fastrtps]==7.1.6",
    "ros-jazzy-common-interfaces==5.3.6",
]

TEST_REQUIRES = [
    "pytest==9.2.0",
    "mypy==2.4.1",
    "ruff==0.17.7",
    "mcap-ros2-support==0.6.0",
    # colcon, to check the ament_python layout (test/test_packaging.py).
    "colcon-core==0.21.3",
    "colcon-ros==0.5.0",
    "colcon-python-setup-py==0.2.9",
    "colcon-recursive-crawl==0.2.3",
    "colcon-package-information==0.4.1",
    # colcon's ament_python build runs this setup.py with the venv's setuptools.
    "setuptools==79.0.1",
]


def _config_files() -> list[str]:
    return sorted(p.relative_to(HERE).as_posix() for p in (HERE / "config").glob("*.yaml"))


setup(
    name=PACKAGE_NAME,
    version="0.1.0",
    description="Fractional-order PD controllers for a motor axis (ROS 2 Jazzy).",
    maintainer="fracpd_ros maintainers",
    maintainer_email="fracpd-maintainers@example.com",
    license="Apache-2.0",
    python_requires=">=3.11",
    packages=find_packages(include=[PACKAGE_NAME, f"{PACKAGE_NAME}.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE_NAME}"]),
        (f"share/{PACKAGE_NAME}", ["package.xml"]),
        (f"share/{PACKAGE_NAME}/config", _config_files()),
    ],
    install_requires=INSTALL_REQUIRES,
    extras_require={"test": TEST_REQUIRES},
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
