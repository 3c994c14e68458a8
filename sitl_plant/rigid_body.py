"""6-DOF rigid-body dynamics of the quadrotor (Velosa 2011, ch. III).

State (13 floats, quaternion form of eq. 3.38), index names in ``IDX``:
    n, e, d      position of the CG in the earth frame, NED [m]
    u, v, w      velocity of the CG in the body frame, FRD [m/s]
    qw..qz       attitude quaternion body->NED, scalar first [-]
    p, q, r      body angular rates, FRD [rad/s]

Seed eq. 3.38 prints q2' = (Q q0 - R q1 - P q3)/2; the Hamilton product that
the rest of eq. 3.38 (its rotation matrix) implies has ``+ P q3``, which is what
is used here: with the printed sign the quaternion and Euler forms disagree.

The Euler form (eq. 3.37, state [n e d u v w phi theta psi p q r]) is kept as a
test oracle only.

Forces/moments are held constant over one integration step (zero-order hold of
the motor outputs); velocity-dependent drag and the rotor gyroscopic torque are
evaluated inside the derivative.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

IDX = {name: i for i, name in enumerate(
    ["n", "e", "d", "u", "v", "w", "qw", "qx", "qy", "qz", "p", "q", "r"])}
STATE_NAMES = tuple(IDX)


@dataclass
class BodyInputs:
    """Inputs held over one step. Body-frame forces exclude gravity and drag."""
    force_frd_n: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_frd_nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotor_momentum_z_nms: float = 0.0   # sum of rotor angular momenta along body z (FRD)
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    disturbance_ned_n: tuple[float, float, float] = (0.0, 0.0, 0.0)


def rotation_matrix(q0: float, q1: float, q2: float, q3: float) -> tuple[float, ...]:
    """Body->NED rotation of q_wxyz, row by row (r11, r12, r13, r21, ..., r33)."""
    s0, s1, s2, s3 = q0 * q0, q1 * q1, q2 * q2, q3 * q3
    return (s0 + s1 - s2 - s3, 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q1 * q2 + q0 * q3), s0 - s1 + s2 - s3, 2.0 * (q2 * q3 - q0 * q1),
            2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), s0 - s1 - s2 + s3)


def applied_force_frd(inp: BodyInputs, kd: float, r11, r12, r13, r21, r22, r23, r31, r32, r33,
                       u: float, v: float, w: float) -> tuple[float, float, float]:
    """Motor force + linear drag on the air-relative velocity + disturbance, body axes [N]."""
    wn, we, wd = inp.wind_ned_m_s
    dn, de, dd = inp.disturbance_ned_n
    fx, fy, fz = inp.force_frd_n
    return (fx - kd * (u - (r11 * wn + r21 * we + r31 * wd)) + r11 * dn + r21 * de + r31 * dd,
            fy - kd * (v - (r12 * wn + r22 * we + r32 * wd)) + r12 * dn + r22 * de + r32 * dd,
            fz - kd * (w - (r13 * wn + r23 * we + r33 * wd)) + r13 * dn + r23 * de + r33 * dd)


# The rates of eq. 3.38 with drag, wind and gyroscopic torque. They read the ten states u..r and
# the held inputs (``RigidBody.held_inputs``), never position or time. Written once, as plain
# straight-line functions: ``RigidBody.derivative`` calls them, and integrators.fuse inlines
# their bodies into each stage of a fused integrator step (the plant's hot path).


def rates(u, v, w, q0, q1, q2, q3, p, q, r,
          fx0, fy0, fz0, mx, my, mz, hz, wn, we, wd, dn, de, dd, m, g, kd, ixx, iyy, izz, kzy, kxz, kyx):
    """dx/dt (13 rates) at the ten states that feed back and the held inputs."""
    # rotation body->NED
    s0 = q0 * q0
    s1 = q1 * q1
    s2 = q2 * q2
    s3 = q3 * q3
    r11 = s0 + s1 - s2 - s3
    r12 = 2.0 * (q1 * q2 - q0 * q3)
    r13 = 2.0 * (q1 * q3 + q0 * q2)
    r21 = 2.0 * (q1 * q2 + q0 * q3)
    r22 = s0 - s1 + s2 - s3
    r23 = 2.0 * (q2 * q3 - q0 * q1)
    r31 = 2.0 * (q1 * q3 - q0 * q2)
    r32 = 2.0 * (q2 * q3 + q0 * q1)
    r33 = s0 - s1 - s2 + s3
    # normalisation feedback (the gamma q term of eq. 3.38)
    gam = 1.0 - (s0 + s1 + s2 + s3)
    return (
        r11 * u + r12 * v + r13 * w,
        r21 * u + r22 * v + r23 * w,
        r31 * u + r32 * v + r33 * w,
        # motor force + disturbance + linear drag on the air-relative velocity
        (fx0 + (r11 * dn + r21 * de + r31 * dd - kd * (u - (r11 * wn + r21 * we + r31 * wd)))) / m
        + g * r31 - q * w + r * v,
        (fy0 + (r12 * dn + r22 * de + r32 * dd - kd * (v - (r12 * wn + r22 * we + r32 * wd)))) / m
        + g * r32 - r * u + p * w,
        (fz0 + (r13 * dn + r23 * de + r33 * dd - kd * (w - (r13 * wn + r23 * we + r33 * wd)))) / m
        + g * r33 - p * v + q * u,
        0.5 * (-p * q1 - q * q2 - r * q3) + gam * q0,
        0.5 * (p * q0 + r * q2 - q * q3) + gam * q1,
        0.5 * (q * q0 - r * q1 + p * q3) + gam * q2,
        0.5 * (r * q0 + q * q1 - p * q2) + gam * q3,
        # Euler's equations plus rotor gyroscopic torque -omega x h (Cardoso 2016, eq. 3.26)
        (mx - q * r * kzy - q * hz) / ixx,
        (my - r * p * kxz + p * hz) / iyy,
        (mz - p * q * kyx) / izz,
    )


def rates_calm(u, v, w, q0, q1, q2, q3, p, q, r,
               fx0, fy0, fz0, mx, my, mz, hz, wn, we, wd, dn, de, dd, m, g, kd, ixx, iyy, izz, kzy, kxz, kyx):
    """``rates`` in calm air without disturbance (``is_calm``), the zero terms not formed.

    fx0 + (0 - kd (u - 0)) is fx0 - kd u to the last bit, zeros of either sign included, as long
    as fx0 is not -0.0 (``is_calm`` leaves that case to ``rates``).
    """
    s0 = q0 * q0
    s1 = q1 * q1
    s2 = q2 * q2
    s3 = q3 * q3
    r11 = s0 + s1 - s2 - s3
    r12 = 2.0 * (q1 * q2 - q0 * q3)
    r13 = 2.0 * (q1 * q3 + q0 * q2)
    r21 = 2.0 * (q1 * q2 + q0 * q3)
    r22 = s0 - s1 + s2 - s3
    r23 = 2.0 * (q2 * q3 - q0 * q1)
    r31 = 2.0 * (q1 * q3 - q0 * q2)
    r32 = 2.0 * (q2 * q3 + q0 * q1)
    r33 = s0 - s1 - s2 + s3
    gam = 1.0 - (s0 + s1 + s2 + s3)
    return (
        r11 * u + r12 * v + r13 * w,
        r21 * u + r22 * v + r23 * w,
        r31 * u + r32 * v + r33 * w,
        (fx0 - kd * u) / m + g * r31 - q * w + r * v,
        (fy0 - kd * v) / m + g * r32 - r * u + p * w,
        (fz0 - kd * w) / m + g * r33 - p * v + q * u,
        0.5 * (-p * q1 - q * q2 - r * q3) + gam * q0,
        0.5 * (p * q0 + r * q2 - q * q3) + gam * q1,
        0.5 * (q * q0 - r * q1 + p * q3) + gam * q2,
        0.5 * (r * q0 + q * q1 - p * q2) + gam * q3,
        (mx - q * r * kzy - q * hz) / ixx,
        (my - r * p * kxz + p * hz) / iyy,
        (mz - p * q * kyx) / izz,
    )


_ZERO3 = (0.0, 0.0, 0.0)
_ZERO6 = _ZERO3 + _ZERO3


def still_air(held_air: tuple) -> bool:
    """No wind, no disturbance and finite drag: ``held_air`` is ``held_inputs()[7:]``."""
    return held_air[:6] == _ZERO6 and math.isfinite(held_air[8])


def no_minus_zero(values) -> bool:
    for v in values:
        if v == 0.0 and math.copysign(1.0, v) < 0.0:
            return False
    return True


def is_calm(held: tuple) -> bool:
    """Whether ``rates_calm`` gives ``rates``' bits for these held inputs: still air and no body
    force component of -0.0."""
    return still_air(held[7:]) and no_minus_zero(held[:3])


class RigidBody:
    """Quadrotor rigid body with diagonal inertia and isotropic linear drag."""

    def __init__(self, mass_kg: float, inertia_kg_m2: tuple[float, float, float],
                 drag_n_s_m: float, gravity_m_s2: float):
        self.mass_kg = mass_kg
        self.ixx, self.iyy, self.izz = inertia_kg_m2
        self.drag_n_s_m = drag_n_s_m
        self.g = gravity_m_s2
        self.inputs = BodyInputs()

    def held_inputs(self) -> tuple:
        """The inputs and constants ``rates`` reads after the states, in its argument order."""
        inp = self.inputs
        ixx, iyy, izz = self.ixx, self.iyy, self.izz
        return (*inp.force_frd_n, *inp.torque_frd_nm, inp.rotor_momentum_z_nms, *inp.wind_ned_m_s,
                *inp.disturbance_ned_n, self.mass_kg, self.g, self.drag_n_s_m, ixx, iyy, izz,
                izz - iyy, ixx - izz, iyy - ixx)

    def derivative(self, t: float, x) -> list[float]:
        """dx/dt of the 13-state quaternion model, ``f(t, x)`` for the generic integrators."""
        return list(rates(*x[3:], *self.held_inputs()))

    def specific_force_frd(self, x) -> tuple[float, float, float]:
        """Non-gravitational acceleration in body axes: what an ideal accelerometer reads."""
        _, _, _, u, v, w, q0, q1, q2, q3, _, _, _ = x
        inp = self.inputs
        fx, fy, fz = inp.force_frd_n
        m, kd = self.mass_kg, self.drag_n_s_m
        if (inp.wind_ned_m_s == _ZERO3 and inp.disturbance_ned_n == _ZERO3 and math.isfinite(kd)
                and no_minus_zero(inp.force_frd_n)):
            # calm air (is_calm): the zero terms of applied_force_frd not formed, the same bits
            return (fx - kd * u) / m, (fy - kd * v) / m, (fz - kd * w) / m
        fx, fy, fz = applied_force_frd(inp, kd, *rotation_matrix(q0, q1, q2, q3), u, v, w)
        return fx / m, fy / m, fz / m

    def derivative_euler(self, t: float, x) -> list[float]:
        """Test oracle: eq. 3.37 (Euler angles Z-Y-X), same forces as ``derivative``."""
        _, _, _, u, v, w, phi, th, psi, p, q, r = x
        inp = self.inputs
        m, g = self.mass_kg, self.g
        cf, sf = math.cos(phi), math.sin(phi)
        ct, st, tt = math.cos(th), math.sin(th), math.tan(th)
        cp, sp = math.cos(psi), math.sin(psi)
        r11, r12, r13 = ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp
        r21, r22, r23 = ct * sp, cf * cp + sf * st * sp, st * cf * sp - sf * cp
        r31, r32, r33 = -st, sf * ct, ct * cf
        fx, fy, fz = applied_force_frd(inp, self.drag_n_s_m, r11, r12, r13, r21, r22, r23,
                                        r31, r32, r33, u, v, w)
        mx, my, mz = inp.torque_frd_nm
        hz = inp.rotor_momentum_z_nms
        ixx, iyy, izz = self.ixx, self.iyy, self.izz
        return [
            r11 * u + r12 * v + r13 * w,
            r21 * u + r22 * v + r23 * w,
            r31 * u + r32 * v + r33 * w,
            fx / m - g * st - q * w + r * v,
            fy / m + g * ct * sf - r * u + p * w,
            fz / m + g * ct * cf - p * v + q * u,
            p + q * tt * sf + r * tt * cf,
            q * cf - r * sf,
            q * sf / ct + r * cf / ct,
            (mx - q * r * (izz - iyy) - q * hz) / ixx,
            (my - r * p * (ixx - izz) + p * hz) / iyy,
            (mz - p * q * (iyy - ixx)) / izz,
        ]


def rotate_body_to_ned(q_wxyz, vec_frd):
    """Rotate a body-frame vector into NED."""
    q0, q1, q2, q3 = q_wxyz
    x, y, z = vec_frd
    s0, s1, s2, s3 = q0 * q0, q1 * q1, q2 * q2, q3 * q3
    return ((s0 + s1 - s2 - s3) * x + 2.0 * (q1 * q2 - q0 * q3) * y + 2.0 * (q1 * q3 + q0 * q2) * z,
            2.0 * (q1 * q2 + q0 * q3) * x + (s0 - s1 + s2 - s3) * y + 2.0 * (q2 * q3 - q0 * q1) * z,
            2.0 * (q1 * q3 - q0 * q2) * x + 2.0 * (q2 * q3 + q0 * q1) * y + (s0 - s1 - s2 + s3) * z)


def rotate_ned_to_body(q_wxyz, vec_ned):
    """Rotate an NED vector into the body frame (transpose of ``rotate_body_to_ned``)."""
    q0, q1, q2, q3 = q_wxyz
    x, y, z = vec_ned
    s0, s1, s2, s3 = q0 * q0, q1 * q1, q2 * q2, q3 * q3
    return ((s0 + s1 - s2 - s3) * x + 2.0 * (q1 * q2 + q0 * q3) * y + 2.0 * (q1 * q3 - q0 * q2) * z,
            2.0 * (q1 * q2 - q0 * q3) * x + (s0 - s1 + s2 - s3) * y + 2.0 * (q2 * q3 + q0 * q1) * z,
            2.0 * (q1 * q3 + q0 * q2) * x + 2.0 * (q2 * q3 - q0 * q1) * y + (s0 - s1 - s2 + s3) * z)
