"""Packaging checks: package.xml, the pip install, and a real ``colcon build``."""

from __future__ import annotations

import importlib
import importlib.metadata
import importlib.util
import json
import os
import re
import subprocess
import sys
import sysconfig
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from rclpy.type_support import check_for_type_support

import fracpd_ros

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "fracpd_ros"
DISTRIBUTION = "fracpd-ros"
# rosdep keys of exec_depends that are plain Python packages -> their import names.
PYTHON_DEPENDS = {"python3-numpy": "numpy", "python3-matplotlib": "matplotlib"}
TIMEOUT_S = 300


def _package_xml() -> ET.Element:
    return ET.parse(REPO / "package.xml").getroot()  # noqa: S314 -- our own file


def _exec_depends() -> list[str]:
    return [(dep.text or "").strip() for dep in _package_xml().iterfind("exec_depend")]


def test_package_xml_identity() -> None:
    root = _package_xml()
    assert root.get("format") == "3"
    assert root.findtext("name") == PACKAGE
    assert root.findtext("version") == fracpd_ros.__version__
    assert root.findtext("license") == "Apache-2.0"
    assert root.findtext("export/build_type") == "ament_python"


def test_dds_stays_on_localhost() -> None:
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"].isdigit()


@pytest.mark.parametrize("dep", _exec_depends())
def test_exec_depend_is_importable(dep: str) -> None:
    module = importlib.import_module(PYTHON_DEPENDS.get(dep, dep))
    if importlib.util.find_spec(f"{module.__name__}.msg") is None:
        return
    # A ROS interface package: load one message's C type support, which also
    # proves the shared libraries resolve (LD_LIBRARY_PATH set by the wheels).
    msgs = importlib.import_module(f"{module.__name__}.msg")
    msg_types = [
        value
        for value in vars(msgs).values()
        if isinstance(value, type) and hasattr(type(value), "__import_type_support__")
    ]
    assert msg_types, f"{dep}.msg defines no message types"
    check_for_type_support(msg_types[0])


def test_console_scripts_on_venv_path() -> None:
    try:
        dist = importlib.metadata.distribution(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        pytest.skip(f"{DISTRIBUTION} is not pip-installed in this environment")
    scripts = [ep.name for ep in dist.entry_points if ep.group == "console_scripts"]
    assert "fracpd-paper" in scripts
    bindir = Path(sysconfig.get_path("scripts"))
    for name in scripts:
        assert os.access(bindir / name, os.X_OK), f"{name} missing from {bindir}"


def _run(
    argv: list[str], *, env: dict[str, str], cwd: Path | None = None
) -> subprocess.CompletedProcess[str]:
    result = subprocess.run(
        argv, capture_output=True, text=True, timeout=TIMEOUT_S, env=env, cwd=cwd, check=False
    )
    assert result.returncode == 0, (
        f"{argv} exited {result.returncode}\n"
        f"--- stdout\n{result.stdout}\n--- stderr\n{result.stderr}"
    )
    return result


@pytest.fixture(scope="module")
def colcon() -> list[str]:
    if importlib.util.find_spec("colcon_ros") is None:
        pytest.skip("colcon-core and colcon-ros are not installed (pip install -e '.[test]')")
    return [str(Path(sys.executable).with_name("colcon"))]


@pytest.fixture(scope="module")
def colcon_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    env = dict(os.environ)
    # No underlay, no user defaults: the build must stand on its own.
    for var in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH"):
        env.pop(var, None)
    env["COLCON_HOME"] = str(tmp_path_factory.mktemp("colcon_home"))
    return env


@pytest.fixture(scope="module")
def colcon_install(
    colcon: list[str], colcon_env: dict[str, str], tmp_path_factory: pytest.TempPathFactory
) -> Path:
    work = tmp_path_factory.mktemp("colcon")
    _run(
        [
            *colcon,
            "--log-base",
            str(work / "log"),
            "build",
            "--base-paths",
            str(REPO),
            "--build-base",
            str(work / "build"),
            "--install-base",
            str(work / "install"),
        ],
        cwd=work,
        env=colcon_env,
    )
    return work / "install"


def _sourced_env(install: Path) -> dict[str, str]:
    """Environment after ``. install/local_setup.sh``, from a shell without ROS set up."""
    env = {
        key: value
        for key, value in os.environ.items()
        # Let the ros-wheels bootstrapper of child Pythons do its work afresh.
        if key not in {"LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "PYTHONPATH"}
    }
    out = _run(
        ["/bin/sh", "-c", '. "$1/local_setup.sh" && env -0', "sh", str(install)], env=env
    ).stdout
    return dict(item.split("=", 1) for item in out.split("\0") if "=" in item)


def test_colcon_identifies_one_ament_python_package(
    colcon: list[str], colcon_env: dict[str, str], tmp_path: Path
) -> None:
    out = _run(
        [*colcon, "--log-base", os.devnull, "list", "--base-paths", str(REPO)],
        cwd=tmp_path,
        env=colcon_env,
    ).stdout
    assert out.rstrip("\n").split("\t") == [PACKAGE, str(REPO), "(ros.ament_python)"]


def test_colcon_install_layout(colcon_install: Path) -> None:
    prefix = colcon_install / PACKAGE
    executable = prefix / "lib" / PACKAGE / "fracpd-paper"
    assert executable.is_file()
    assert os.access(executable, os.X_OK)
    assert (prefix / "share/ament_index/resource_index/packages" / PACKAGE).is_file()
    assert (prefix / "share" / PACKAGE / "package.xml").is_file()


def test_ament_index_resolves_installed_package(colcon_install: Path) -> None:
    probe = (
        "import json, fracpd_ros\n"
        "from ament_index_python.packages import get_package_prefix, get_package_share_directory\n"
        "print(json.dumps({'prefix': get_package_prefix('fracpd_ros'),\n"
        "                  'share': get_package_share_directory('fracpd_ros'),\n"
        "                  'module': fracpd_ros.__file__}))\n"
    )
    # Run outside the repo: `python -c` puts the cwd first on sys.path.
    env = _sourced_env(colcon_install)
    found = json.loads(_run([sys.executable, "-c", probe], env=env, cwd=colcon_install).stdout)
    prefix = colcon_install / PACKAGE
    assert Path(found["prefix"]) == prefix
    assert Path(found["share"]) == prefix / "share" / PACKAGE
    # The built copy, not the editable source tree, is what gets imported.
    assert Path(found["module"]).is_relative_to(prefix / "lib")


def test_installed_executable_runs(colcon_install: Path) -> None:
    # What `ros2 run fracpd_ros fracpd-paper --help` does: <prefix>/lib/<package>/<exe>.
    executable = colcon_install / PACKAGE / "lib" / PACKAGE / "fracpd-paper"
    _run([str(executable), "--help"], env=_sourced_env(colcon_install), cwd=colcon_install)


def _requirement_names(requirements: list[str]) -> set[str]:
    return {
        re.split(r"[\[<>=!~; ]", r, maxsplit=1)[0].lower().replace("_", "-") for r in requirements
    }


def test_install_requires_state_ranges_and_the_constraints_pin_every_package() -> None:
    # A system ROS install keeps its numpy: no exact pin in what `pip install .` asks for.
    dist = importlib.metadata.distribution(DISTRIBUTION)
    required = [r for r in dist.requires or [] if "extra ==" not in r]
    assert required, "no install_requires found"
    assert not [r for r in required if "==" in r], required
    pinned = {}
    for line in (REPO / "constraints.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, _, version = line.partition("==")
            pinned[name.lower().replace("_", "-")] = version
    everything = _requirement_names(list(dist.requires or []))
    assert everything - set(pinned) == set()
    for name in everything:
        assert importlib.metadata.version(name) == pinned[name], name
