"""Demonstrations as versioned LeRobot v3.0 datasets: collect, inspect, visualise, push/pull."""

from gpayn_data.metadata import episodes

__all__ = ["episodes"]
