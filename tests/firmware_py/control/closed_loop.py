"""Closed-loop harness: a control law flying the real plant on truth, 400 Hz lockstep.

The controller sees a ``StateEstimate`` built from ``Plant.truth()`` (optionally
with white noise added, to stand for an estimator's error), its volts go through
``PwmMapper`` (eq. 6.62) and ``Plant.advance``. Records what the inspection specs of
seed 000 sec. 5.1.2 look at: position, NED velocity, body rates.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from firmware_py.control.pwm import PwmMapper
from firmware_py.messages import Reference, StateEstimate
from sitl_plant.plant import Plant


def estimate_from_truth(tr, noise: "EstimateNoise | None" = None, rng=None) -> StateEstimate:
    pos, vel, eul, rates, vb = tr.pos_ned_m, tr.vel_ned_m_s, tr.euler_rad, tr.rates_frd_rad_s, tr.vel_body_m_s
    if noise is not None:
        pos = tuple(a + noise.pos_m * rng.standard_normal() for a in pos)
        vel = tuple(a + noise.vel_m_s * rng.standard_normal() for a in vel)
        eul = tuple(a + noise.angle_rad * rng.standard_normal() for a in eul)
        rates = tuple(a + noise.rate_rad_s * rng.standard_normal() for a in rates)
    return StateEstimate(time_us=tr.time_us, pos_ned_m=pos, vel_ned_m_s=vel, euler_rad=eul,
                         rates_frd_rad_s=rates, vel_body_m_s=vb, accel_ned_m_s2=(0.0, 0.0, 0.0),
                         origin=None, valid=True)


@dataclass(frozen=True)
class EstimateNoise:
    """Per-axis white noise (1 sigma) added to the truth fed to the controller."""
    pos_m: float = 0.0
    vel_m_s: float = 0.0
    angle_rad: float = 0.0
    rate_rad_s: float = 0.0


@dataclass
class Trace:
    t: np.ndarray          # s
    pos: np.ndarray        # (n, 3) NED m
    vel: np.ndarray        # (n, 3) NED m/s
    euler: np.ndarray      # (n, 3) rad
    rates: np.ndarray      # (n, 3) rad/s
    volts: np.ndarray      # (n, 4)
    saturated: np.ndarray  # (n,)

    def window(self, t0: float, t1: float = math.inf) -> np.ndarray:
        return (self.t >= t0) & (self.t < t1)


def fly(controller, reference: Callable[[float], Reference], duration_s: float, *,
        plant: Plant | None = None, noise: EstimateNoise | None = None, seed: int = 0,
        pwm: PwmMapper | None = None) -> Trace:
    p = plant or Plant("savs", sensor_noise=False, motor_lag=True)
    pwm = pwm or PwmMapper()
    rng = np.random.default_rng(seed)
    n = int(round(duration_s * 1e6 / p.period_us))
    t = np.empty(n); pos = np.empty((n, 3)); vel = np.empty((n, 3)); eul = np.empty((n, 3))
    rates = np.empty((n, 3)); volts = np.empty((n, 4)); sat = np.empty(n, dtype=bool)
    controller.armed = True
    for k in range(n):
        tr = p.truth()
        ts = tr.time_us * 1e-6
        out = controller.update(estimate_from_truth(tr, noise, rng), reference(ts))
        t[k] = ts; pos[k] = tr.pos_ned_m; vel[k] = tr.vel_ned_m_s; eul[k] = tr.euler_rad
        rates[k] = tr.rates_frd_rad_s; volts[k] = out.volts_v; sat[k] = out.saturated
        p.advance(pwm(out.volts_v, controller.armed))
    return Trace(t, pos, vel, eul, rates, volts, sat)


def hold(pos_ned_m, yaw_rad: float = 0.0) -> Callable[[float], Reference]:
    ref = Reference(tuple(float(v) for v in pos_ned_m), yaw_rad=yaw_rad)
    return lambda t: ref


def schedule(*legs: tuple[float, tuple[float, float, float]], yaw_rad: float = 0.0
             ) -> Callable[[float], Reference]:
    """Piecewise-constant position reference: legs of (start time s, NED position)."""
    refs = [(t0, Reference(tuple(float(v) for v in p), yaw_rad=yaw_rad)) for t0, p in legs]

    def ref(t: float) -> Reference:
        cur = refs[0][1]
        for t0, r in refs:
            if t >= t0:
                cur = r
        return cur
    return ref


def overshoot_fraction(x: np.ndarray, start: float, target: float) -> float:
    """Largest excursion beyond ``target`` as a fraction of |target - start|."""
    span = target - start
    beyond = (x - target) * np.sign(span)
    return max(float(beyond.max()), 0.0) / abs(span)
