"""The control laws and what the package says about each: names, gains, colours.

One home for each law's facts: the node parameter names of its gains, the
dimensionless parameters of Eqs. 11–13, its label in tables and plots and the
paper's colour for it (Figures 9–20).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from types import MappingProxyType
from typing import Final


class Law(StrEnum):
    """The three control laws of the paper."""

    PD = "pd"
    """M = K_p e + K_d ė."""
    PD_MU = "pd_mu"
    """M = K_p e + K_fd D^μ e (Eq. 6)."""
    PDD_HALF = "pdd_half"
    """M = K_p e + K_d ė + K_hd D^{1/2} e (Eq. 7)."""

    @property
    def info(self) -> LawInfo:
        """What the package says about this law."""
        return LAW_INFO[self]


@dataclass(frozen=True, slots=True)
class LawInfo:
    """Names, gains and plot style of one law.

    Attributes
    ----------
    label : str
        Plain-text name for tables and logs, e.g. ``PDD^1/2``.
    tex : str
        Matplotlib mathtext name, e.g. ``PDD$^{1/2}$``.
    colour : str
        The paper's colour for the law in Figures 9–20.
    gains : tuple of str
        Dimensional gains beyond K_p (attribute names of
        :class:`~fracpd_ros.core.gains.Gains`, and node parameter names).
    dimensionless : tuple of str
        Dimensionless parameters (attribute names of
        :class:`~fracpd_ros.core.gains.Tuning`, Eqs. 11–13).

    """

    label: str
    tex: str
    colour: str
    gains: tuple[str, ...]
    dimensionless: tuple[str, ...]


LAW_INFO: Final = MappingProxyType(
    {
        Law.PD: LawInfo("PD", "PD", "green", ("kd",), ("zeta",)),
        Law.PD_MU: LawInfo("PD^mu", r"PD$^\mu$", "red", ("kfd", "mu"), ("mu", "phi")),
        Law.PDD_HALF: LawInfo("PDD^1/2", r"PDD$^{1/2}$", "blue", ("kd", "khd"), ("zeta", "psi")),
    }
)
"""Each law's :class:`LawInfo`."""

GAINS: Final = ("kp", "kd", "khd", "kfd")
"""Every dimensional gain, in the order of :class:`~fracpd_ros.core.gains.Gains` (the order μ
is with the dimensionless parameters)."""
DIMENSIONLESS: Final = ("mu", "zeta", "psi", "phi")
"""Every dimensionless parameter (attributes of :class:`~fracpd_ros.core.gains.Tuning`)."""
GAIN_SYMBOLS: Final = MappingProxyType(
    {"kp": "Kp", "kd": "Kd", "khd": "Khd", "kfd": "Kfd", "mu": "mu"}
)
"""The paper's symbols for the gains (Table 3's column names)."""
