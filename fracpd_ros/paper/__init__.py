"""Reproduction of the paper's tables and figures from the core."""

from fracpd_ros.paper.tables import Reproduction, reproduce, trajectory_runs

__all__ = ["Reproduction", "reproduce", "trajectory_runs"]
