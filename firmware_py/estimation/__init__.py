"""Discrete steady-state Kalman estimator (seed 001 ch. V): pure maths, no MAVLink, no HAL.

    from firmware_py.estimation import Estimator, EstimatorConfig
    est = Estimator(model, EstimatorConfig(), loop_rate_hz=400.0)
    state = est.update(frame, u_volts)      # once per loop tick -> messages.StateEstimate

Rooms: design.py (models, c2d, dlqe, run once) and riccati.py; gains.py (the tick's constants);
estimator.py (the tick: prediction, tilt, and the order of the updates); attitude.py (angles,
rates, gyro bias, heading); nav.py (position/velocity/bias and the GPS delay line); baro.py,
gps.py (their channels); origin.py (the NED origin); status.py (what it reports).
"""
from .design import (EstimatorConfig, EstimatorDesign, KalmanDesign, attitude_model, design_estimator,
                     pressure_altitude_m, seed_attitude_design, van_loan_qd)
from .estimator import Estimator
from .status import EstimatorStatus

__all__ = ["Estimator", "EstimatorConfig", "EstimatorDesign", "EstimatorStatus", "KalmanDesign",
           "attitude_model", "design_estimator", "pressure_altitude_m", "seed_attitude_design",
           "van_loan_qd"]
