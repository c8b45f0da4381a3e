"""Kite unit: point-mass kite, elastic tether, flight controller and path planners.

Plain Python over a compiled (numba) kernel; no FMI imports (MODEL.md section 1).
"""

from kite_unit.parameters import ControllerParameters, KiteParameters, PlannerParameters

__all__ = ["ControllerParameters", "KiteParameters", "PlannerParameters"]
