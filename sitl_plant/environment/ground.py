"""Flat ground at the home altitude (NED d = 0).

A rigid, perfectly inelastic contact: the vehicle never goes below d = 0, its
downward velocity is removed on contact (so a touchdown does not bounce), and
while the rotors cannot lift it the vehicle rests: velocities and rates zero,
roll and pitch level, heading kept.
"""
from __future__ import annotations

from quadsitl_common.rotations import euler_from_quat, quat_from_euler

from ..rigid_body import rotate_body_to_ned, rotate_ned_to_body


def constrain(x: list[float], lifting: bool) -> bool:
    """Apply the contact to state ``x`` in place. Returns True while resting on the ground.

    ``lifting``: the non-gravitational force pushes up harder than gravity pulls.
    """
    if x[2] < 0.0:
        return False
    x[2] = 0.0
    q = (x[6], x[7], x[8], x[9])
    if not lifting:
        _, _, psi = euler_from_quat(*q)
        x[6], x[7], x[8], x[9] = quat_from_euler(0.0, 0.0, psi)
        for i in (3, 4, 5, 10, 11, 12):
            x[i] = 0.0
        return True
    vn, ve, vd = rotate_body_to_ned(q, (x[3], x[4], x[5]))
    if vd > 0.0:
        x[3], x[4], x[5] = rotate_ned_to_body(q, (vn, ve, 0.0))
    return False
