"""What ``recorder_node`` writes into a bag's ``custom_data`` to name the run, and reading it.

- :data:`PARAMETERS_KEY`: JSON ``{node: {parameter: value}}`` of the nodes whose
  parameters name the run (fetched through their parameter services);
- :data:`PARAMETER_CHANGES_KEY`: JSON list of ``[receive time ns, node, name,
  value]`` from ``/parameter_events`` while recording (``value`` null: deleted).
"""

from __future__ import annotations

import json
from typing import TYPE_CHECKING, Final

if TYPE_CHECKING:
    from fracpd_ros.aliases import ParameterValue
    from fracpd_ros.bag.reader import BagInfo

PARAMETERS_KEY: Final = "fracpd.parameters"
PARAMETER_CHANGES_KEY: Final = "fracpd.parameter_changes"


def _plain(value: object) -> ParameterValue | None:
    """A JSON parameter value in the package's form (arrays as tuples); None if unset."""
    if isinstance(value, bool | int | float | str):
        return value
    if isinstance(value, list):
        return tuple(str(v) for v in value)
    return None


def run_parameters(info: BagInfo) -> dict[str, dict[str, ParameterValue]]:
    """``{node: {name: value}}`` stored under :data:`PARAMETERS_KEY` (empty if none)."""
    loaded: dict[str, dict[str, object]] = json.loads(info.custom_data.get(PARAMETERS_KEY, "{}"))
    plain: dict[str, dict[str, ParameterValue]] = {}
    for node, values in loaded.items():
        converted = {name: _plain(value) for name, value in values.items()}
        plain[node] = {name: value for name, value in converted.items() if value is not None}
    return plain


def parameter_changes(info: BagInfo) -> list[tuple[int, str, str, object]]:
    """The ``(receive time ns, node, name, value)`` stored under :data:`PARAMETER_CHANGES_KEY`."""
    changes: list[list[object]] = json.loads(info.custom_data.get(PARAMETER_CHANGES_KEY, "[]"))
    return [(int(str(c[0])), str(c[1]), str(c[2]), c[3]) for c in changes]
