import itertools
from pathlib import Path

import pytest
import rclpy
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.utilities import try_shutdown

from fracpd_ros.core import Gains, Tuning
from fracpd_ros.loop.parameters import CONTROLLER_PARAMETERS, controller_gains, defaults
from fracpd_ros.topics import CONTROLLER_NODE as NODE_NAME
from fracpd_ros.tuning import TuningError, node_parameters, params_file_text, write_params_file
from fracpd_ros.tuning.params import summary

# This module's DDS domains; other test modules use other ranges.
_DOMAINS = itertools.count(200)


def load_with_rcl(path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, Parameter]:
    """The parameters a node named fracpd_controller gets from ``--params-file path``."""
    domain = next(_DOMAINS)
    assert domain <= 210
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    context = Context()
    rclpy.init(args=["--ros-args", "--params-file", str(path)], context=context)
    try:
        node = Node(
            NODE_NAME,
            context=context,
            automatically_declare_parameters_from_overrides=True,
            start_parameter_services=False,
            enable_rosout=False,
        )
        names = node.list_parameters([], 0).names
        parameters = dict(zip(names, node.get_parameters(names), strict=True))
        node.destroy_node()
    finally:
        try_shutdown(context=context)
    return parameters


def test_params_file_loads_in_rcl_with_the_law_gains_as_doubles(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # Tiny gains print in exponent form (1e-05); they must still load as doubles.
    gains = Gains.pdd_half(0.25, kd=1e-05, khd=0.127)
    path = tmp_path / "params.yaml"
    write_params_file(path, node_parameters(gains, 1.04e-3))
    loaded = load_with_rcl(path, monkeypatch)
    assert set(loaded) >= {"law", "kp", "kd", "khd", "inertia"}
    assert "kfd" not in loaded
    assert "mu" not in loaded
    assert loaded["law"].type_ is Parameter.Type.STRING
    assert loaded["law"].value == "pdd_half"
    for name, value in (("kp", 0.25), ("kd", 1e-05), ("khd", 0.127), ("inertia", 1.04e-3)):
        assert loaded[name].type_ is Parameter.Type.DOUBLE
        assert loaded[name].value == value


@pytest.mark.parametrize(
    "tuning", [Tuning.pd(1.0), Tuning.pd_mu(0.8, 3.832), Tuning.pdd_half(1.1096, 2.0)]
)
def test_controller_node_reads_the_same_gains_back(
    tuning: Tuning, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The controller node's own parameter handling, fed what rcl loads from the file.
    gains = tuning.gains(0.25, 1.04e-3)
    path = tmp_path / "params.yaml"
    write_params_file(path, node_parameters(gains, 1.04e-3))
    loaded = load_with_rcl(path, monkeypatch)
    values = defaults(CONTROLLER_PARAMETERS)
    values |= {name: p.value for name, p in loaded.items() if name in values}
    assert controller_gains(values) == gains


def test_each_law_writes_only_its_own_gains() -> None:
    assert list(node_parameters(Gains.pd(0.25, 0.03), 1e-3)) == ["law", "kp", "kd", "inertia"]
    pd_mu = node_parameters(Gains.pd_mu(0.25, 0.105, 0.8), 1e-3)
    assert pd_mu == {"law": "pd_mu", "kp": 0.25, "kfd": 0.105, "mu": 0.8, "inertia": 1e-3}
    text = params_file_text(pd_mu)
    assert text.splitlines() == [
        "fracpd_controller:",
        "  ros__parameters:",
        "    law: pd_mu",
        "    kp: 0.25",
        "    kfd: 0.105",
        "    mu: 0.8",
        "    inertia: 0.001",
    ]
    assert "    kp: 1.0e+20" in params_file_text({"kp": 1e20})


def test_summary_has_all_node_parameter_names() -> None:
    tuning = Tuning.pd_mu(0.8, 3.75)
    gains = tuning.gains(0.25, 1.04e-3)
    record = summary(tuning, gains, 1.04e-3)
    assert list(record) == [
        "law",
        "mu",
        "zeta",
        "psi",
        "phi",
        "kp",
        "kd",
        "khd",
        "kfd",
        "inertia",
    ]
    assert record["kfd"] == gains.kfd
    assert list(summary(tuning, None, None)) == ["law", "mu", "zeta", "psi", "phi"]


def test_bad_inertia() -> None:
    with pytest.raises(TuningError, match=r"inertia=-1\.0"):
        node_parameters(Gains.pd(0.25, 0.03), -1.0)
