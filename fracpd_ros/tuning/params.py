"""Gains as the controller node's parameters, and the ROS 2 params-file that holds them."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from fracpd_ros import topics
from fracpd_ros.core import DIMENSIONLESS, GAINS, Gains, Tuning
from fracpd_ros.loop.parameters import params_file_text as node_params_file_text
from fracpd_ros.loop.parameters import write_params_file as write_node_params_file
from fracpd_ros.tuning.errors import TuningError

if TYPE_CHECKING:
    from collections.abc import Mapping
    from pathlib import Path

    from fracpd_ros.aliases import ParameterValue


def node_parameters(gains: Gains, inertia_kgm2: float) -> dict[str, ParameterValue]:
    """``law``, ``kp``, the law's own gains (:attr:`LawInfo.gains`) and ``inertia`` (J, kg·m²)."""
    if not (math.isfinite(inertia_kgm2) and inertia_kgm2 > 0.0):
        msg = f"inertia={inertia_kgm2!r} kg·m²: must be finite and > 0"
        raise TuningError(msg)
    return {"law": gains.law.value, **gains.own(), "inertia": float(inertia_kgm2)}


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


def params_file_text(parameters: Mapping[str, ParameterValue]) -> str:
    """The ROS 2 params-file (``--ros-args --params-file``) for ``controller_node``."""
    return node_params_file_text(topics.CONTROLLER_NODE, parameters)


def write_params_file(path: Path, parameters: Mapping[str, ParameterValue]) -> None:
    """Write :func:`params_file_text` to ``path`` (UTF-8)."""
    write_node_params_file(path, topics.CONTROLLER_NODE, parameters)
