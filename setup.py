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
    "fracpd-bringup = fracpd_ros.bringup.cli:main",
    "recorder_node = fracpd_ros.nodes.recorder_node:main",
    "fracpd-analyze = fracpd_ros.bag.analyze_cli:main",
]

# Ranges, not pins: `pip install .` into a system ROS 2 Jazzy (Ubuntu 24.04: numpy 1.26,
# matplotlib 3.6, PyYAML 6.0) keeps the system's packages. The exact versions tested
# are in constraints.txt, which `make venv` (and CI) install with.
INSTALL_REQUIRES = [
    "numpy>=1.26",
    "matplotlib>=3.6",
    "PyYAML>=6.0",
    # bag/_rosbags_compat.py overrides rosbags internals; its test fails on another version.
    "rosbags>=0.11.9,<0.12",
    # Salvage of unclosed bags: mcap's stream reader, zstd for compressed chunks and files.
    "mcap>=1.6,<2",
    "zstandard",
    "backports.zstd; python_version < '3.14'",
]

EXTRAS_REQUIRE = {
    # ROS 2 Jazzy from PyPI wheels, where no system ROS provides rclpy and the messages.
    "ros": [
        "ros-jazzy-rclpy[fastrtps]",
        "ros-jazzy-common-interfaces",
    ],
    "test": [
        "pytest",
        "mypy",
        "ruff",
        "types-PyYAML",
        "mcap-ros2-support",
        # colcon, to check the ament_python layout (test/test_packaging.py).
        "colcon-core",
        "colcon-ros",
        "colcon-python-setup-py",
        "colcon-recursive-crawl",
        "colcon-package-information",
        # colcon's ament_python build runs this setup.py with the venv's setuptools.
        "setuptools",
    ],
}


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
    extras_require=EXTRAS_REQUIRE,
    entry_points={"console_scripts": CONSOLE_SCRIPTS},
)
