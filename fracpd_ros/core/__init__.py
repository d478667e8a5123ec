"""Numerical core of fracpd_ros: fractional PD laws, plant, simulation, metrics.

Depends on numpy only (no ROS), so the nodes, the simulators and the offline
tools all run the same code.
"""

from fracpd_ros.core.controller import (
    ControllerConfig,
    ControlOutput,
    DerivativeSource,
    FractionalController,
)
from fracpd_ros.core.errors import CoreError
from fracpd_ros.core.gains import Gains, Term, Tuning, natural_frequency
from fracpd_ros.core.grunwald import GLFilter, gl_dc_gain, gl_derivative, gl_weights
from fracpd_ros.core.laplace import FractionalLoop, LoopBatch, TermBatch, talbot
from fracpd_ros.core.laws import DIMENSIONLESS, GAIN_SYMBOLS, GAINS, LAW_INFO, Law, LawInfo
from fracpd_ros.core.metrics import (
    TRACKING_COLUMNS,
    StepMetrics,
    StepMetricsBatch,
    TrackingMetrics,
    step_metrics,
    step_metrics_batch,
    tracking_metrics,
    tracking_metrics_from_series,
)
from fracpd_ros.core.paper_setup import (
    PAPER_FRICTION_KF,
    PAPER_INERTIA_KGM2,
    PAPER_KP,
    PAPER_MEMORY,
    PAPER_OMEGA_N_RAD_S,
    PAPER_SAMPLE_TIME_S,
    PAPER_SETTLE_S,
    PAPER_TORQUE_LIMIT_NM,
    PAPER_TRAJECTORY,
    TABLE3_GAINS,
    TRAJECTORY_TUNINGS,
    TUNING_INERTIA_KGM2,
)
from fracpd_ros.core.plant import (
    RotorParameters,
    RotorPlant,
    RotorState,
    zoh_coefficients,
)
from fracpd_ros.core.setpoints import (
    Onset,
    SetPoint,
    SetPointSample,
    StepSetPoint,
    TrapezoidalProfile,
)
from fracpd_ros.core.simulation import (
    SimulationResult,
    continuous_response,
    simulate_continuous,
    simulate_discrete,
    step_response,
    step_responses,
)

__all__ = [
    "DIMENSIONLESS",
    "GAINS",
    "GAIN_SYMBOLS",
    "LAW_INFO",
    "PAPER_FRICTION_KF",
    "PAPER_INERTIA_KGM2",
    "PAPER_KP",
    "PAPER_MEMORY",
    "PAPER_OMEGA_N_RAD_S",
    "PAPER_SAMPLE_TIME_S",
    "PAPER_SETTLE_S",
    "PAPER_TORQUE_LIMIT_NM",
    "PAPER_TRAJECTORY",
    "TABLE3_GAINS",
    "TRACKING_COLUMNS",
    "TRAJECTORY_TUNINGS",
    "TUNING_INERTIA_KGM2",
    "ControlOutput",
    "ControllerConfig",
    "CoreError",
    "DerivativeSource",
    "FractionalController",
    "FractionalLoop",
    "GLFilter",
    "Gains",
    "Law",
    "LawInfo",
    "LoopBatch",
    "Onset",
    "RotorParameters",
    "RotorPlant",
    "RotorState",
    "SetPoint",
    "SetPointSample",
    "SimulationResult",
    "StepMetrics",
    "StepMetricsBatch",
    "StepSetPoint",
    "Term",
    "TermBatch",
    "TrackingMetrics",
    "TrapezoidalProfile",
    "Tuning",
    "continuous_response",
    "gl_dc_gain",
    "gl_derivative",
    "gl_weights",
    "natural_frequency",
    "simulate_continuous",
    "simulate_discrete",
    "step_metrics",
    "step_metrics_batch",
    "step_response",
    "step_responses",
    "talbot",
    "tracking_metrics",
    "tracking_metrics_from_series",
    "zoh_coefficients",
]
