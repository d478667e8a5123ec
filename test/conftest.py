"""Shared pytest configuration: keep any DDS traffic on this machine."""

import os

# Forced, not defaulted: tests must never discover peers beyond localhost.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.pop("ROS_STATIC_PEERS", None)
os.environ.setdefault("ROS_DOMAIN_ID", "42")
