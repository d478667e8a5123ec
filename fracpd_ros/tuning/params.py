"""Gains as the controller node's parameters, and the ROS 2 params-file that holds them."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Final

from fracpd_ros.core import Gains, Law, Tuning
from fracpd_ros.tuning.errors import TuningError

if TYPE_CHECKING:
    from pathlib import Path

NODE_NAME: Final = "fracpd_controller"
"""Name of the controller node whose parameters the file sets."""
LAW_GAINS: Final = {Law.PD: ("kd",), Law.PD_MU: ("kfd", "mu"), Law.PDD_HALF: ("kd", "khd")}
"""The node parameters each law uses beyond ``law``, ``kp`` and ``inertia``."""
LAW_PARAMETERS: Final = {Law.PD: ("zeta",), Law.PD_MU: ("mu", "phi"), Law.PDD_HALF: ("zeta", "psi")}
"""The dimensionless parameters of each law (Eqs. 11–13)."""
DIMENSIONLESS: Final = ("mu", "zeta", "psi", "phi")
GAINS: Final = ("kp", "kd", "khd", "kfd")

ParameterValue = str | float


def node_parameters(gains: Gains, inertia_kgm2: float) -> dict[str, ParameterValue]:
    """``law``, ``kp``, the law's own gains (:data:`LAW_GAINS`) and ``inertia`` (J in kg·m²)."""
    if not (math.isfinite(inertia_kgm2) and inertia_kgm2 > 0.0):
        msg = f"inertia={inertia_kgm2!r} kg·m²: must be finite and > 0"
        raise TuningError(msg)
    own = {name: float(getattr(gains, name)) for name in LAW_GAINS[gains.law]}
    return {"law": gains.law.value, "kp": gains.kp, **own, "inertia": float(inertia_kgm2)}


def summary(
    tuning: Tuning, gains: Gains | None, inertia_kgm2: float | None
) -> dict[str, ParameterValue]:
    """All of the node's parameter names for a set: law, μ, ζ, ψ, φ and, with gains, K's and J.

    Parameters the law does not use are 0 (μ = 1), as in :class:`~fracpd_ros.core.Tuning`.
    """
    values: dict[str, ParameterValue] = {"law": tuning.law.value}
    values |= {name: float(getattr(tuning, name)) for name in DIMENSIONLESS}
    if gains is not None and inertia_kgm2 is not None:
        values |= {name: float(getattr(gains, name)) for name in GAINS}
        values["inertia"] = float(inertia_kgm2)
    return values


def _yaml_scalar(value: ParameterValue) -> str:
    """A plain YAML scalar; floats always carry a '.' so every loader reads a double."""
    if isinstance(value, str):
        return value
    text = repr(float(value))
    mantissa, _, exponent = text.partition("e")
    if "." not in mantissa:
        mantissa += ".0"
    return f"{mantissa}e{exponent}" if exponent else mantissa


def params_file_text(parameters: dict[str, ParameterValue]) -> str:
    """The ROS 2 params-file (``--ros-args --params-file``) for :data:`NODE_NAME`."""
    lines = [f"{NODE_NAME}:", "  ros__parameters:"]
    lines += [f"    {name}: {_yaml_scalar(value)}" for name, value in parameters.items()]
    return "\n".join(lines) + "\n"


def write_params_file(path: Path, parameters: dict[str, ParameterValue]) -> None:
    """Write :func:`params_file_text` to ``path`` (UTF-8)."""
    path.write_text(params_file_text(parameters), encoding="utf-8")
