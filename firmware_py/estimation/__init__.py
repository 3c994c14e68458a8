"""Discrete steady-state Kalman estimator (seed 001 ch. V): pure maths, no MAVLink, no HAL.

    from firmware_py.estimation import Estimator, EstimatorConfig
    est = Estimator(model, EstimatorConfig(), loop_rate_hz=400.0)
    state = est.update(frame, u_volts)      # once per loop tick -> messages.StateEstimate
"""
from .design import (EstimatorConfig, EstimatorDesign, KalmanDesign, attitude_model, design_estimator,
                     pressure_altitude_m, seed_attitude_design, van_loan_qd)
from .estimator import Estimator
from .status import EstimatorStatus

__all__ = ["Estimator", "EstimatorConfig", "EstimatorDesign", "EstimatorStatus", "KalmanDesign",
           "attitude_model", "design_estimator", "pressure_altitude_m", "seed_attitude_design",
           "van_loan_qd"]
