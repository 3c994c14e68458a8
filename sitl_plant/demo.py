"""Open-loop plant demo: a scripted pulse sequence, and a short truth table.

Runs the plant alone (no firmware): spin up on the ground, climb, then hover
pulse widths with a roll pulse (motor 4 over 2) and a pitch pulse (1 over 3).
"""
from __future__ import annotations

import math

from quadsitl_common.esc import volts_to_pulse_us

from .plant import Plant

HOVER_PWM = volts_to_pulse_us(2.852)          # seed 001 eq. 6.62 at the hover voltage


def pulse_sequence(t_s: float) -> list[float]:
    if t_s < 0.5:
        return [1000.0] * 4
    if t_s < 1.5:
        return [1500.0] * 4
    pwm = [HOVER_PWM] * 4
    # the airframe is lively (seed 001's B matrix: 183 rad/s^2 per volt), so small pulses
    if 3.0 <= t_s < 3.1:
        pwm[3] += 2; pwm[1] -= 2
    if 4.0 <= t_s < 4.1:
        pwm[0] += 2; pwm[2] -= 2
    return pwm


def main(duration_s: float = 5.0) -> None:
    plant = Plant("savs", seed=1)
    print("quadsitl plant demo: airframe savs (seed 001), '+' frame, open loop, 400 Hz sensors")
    print(f"{'t [s]':>6} {'pwm1..4 [us]':>24} {'alt [m]':>8} {'vz up':>7} "
          f"{'roll':>7} {'pitch':>7} {'yaw':>7} {'acc z':>7} {'batt V':>7}")
    every = round(0.25e6 / plant.period_us)
    k = 0
    while plant.time_us < duration_s * 1e6:
        s = plant.sample()
        pwm = pulse_sequence(s.time_us * 1e-6)
        if k % every == 0:
            tr = s.truth
            r, p, y = (math.degrees(a) for a in tr.euler_rad)
            print(f"{s.time_us * 1e-6:6.2f} {' '.join(f'{v:5.0f}' for v in pwm):>24} "
                  f"{-tr.pos_ned_m[2]:8.3f} {-tr.vel_ned_m_s[2]:7.3f} {r:7.2f} {p:7.2f} {y:7.2f} "
                  f"{s.accel_frd_m_s2[2]:7.2f} {min(tr.battery_v):7.2f}")
        plant.advance(pwm)
        k += 1
    b = plant.batteries()[0]
    print(f"pack: {b.voltage_v:.2f} V, {b.current_a:.2f} A, {b.consumed_mah:.1f} mAh used")


if __name__ == "__main__":
    main()
