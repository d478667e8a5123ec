"""Fractional-order PD control of a motor axis, packaged for ROS 2 Jazzy."""

__version__ = "0.1.0"
