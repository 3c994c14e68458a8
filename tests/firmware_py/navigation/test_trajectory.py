"""The smooth 3-D reference and the yaw reference (trajectory.py) on their own."""
import math

import pytest

from firmware_py.navigation.trajectory import PathLimits, PathTracker, YawTracker, direction_speed_limit

DT = 0.0025
LIM = PathLimits(xy_vel_m_s=4.0, up_vel_m_s=2.0, down_vel_m_s=1.0, acc_m_s2=2.0, max_speed_m_s=4.0)


def norm(v):
    return math.sqrt(sum(x * x for x in v))


def run(tr, target, seconds, lim=LIM):
    out = []
    for _ in range(round(seconds / DT)):
        tr.step(target, lim, DT)
        out.append((tr.pos, tr.vel, tr.acc))
    return out


def test_direction_limit_takes_the_tightest_of_horizontal_climb_descent_and_3d_speed():
    assert direction_speed_limit((1.0, 0.0, 0.0), LIM) == pytest.approx(4.0)
    assert direction_speed_limit((0.0, 0.0, -1.0), LIM) == pytest.approx(2.0)
    assert direction_speed_limit((0.0, 0.0, 1.0), LIM) == pytest.approx(1.0)
    u = (math.sqrt(0.5), 0.0, math.sqrt(0.5))           # 45 deg down: the descent rate binds
    assert direction_speed_limit(u, LIM) == pytest.approx(1.0 / math.sqrt(0.5))


def test_a_long_leg_reaches_the_target_at_rest_within_speed_and_acceleration_limits():
    tr = PathTracker((0.0, 0.0, -5.0))
    target = (60.0, 30.0, -8.0)
    out = run(tr, target, 40.0)
    assert tr.arrived(target)
    assert max(norm(v) for _, v, _ in out) <= 4.0 + 1e-9
    assert max(norm(a) for _, _, a in out) <= 2.0 + 1e-9
    assert max(-v[2] for _, v, _ in out) <= 2.0 + 1e-9
    # straight: every point on the segment (within a few mm)
    d = [t - s for t, s in zip(target, (0.0, 0.0, -5.0))]
    L = norm(d)
    for p, _, _ in out:
        r = [x - s for x, s in zip(p, (0.0, 0.0, -5.0))]
        along = sum(a * b for a, b in zip(r, d)) / L
        assert norm([x - along * y / L for x, y in zip(r, d)]) < 0.005
        assert -0.01 < along < L + 0.01          # no overshoot past the target


def test_acceleration_is_continuous_and_jerk_bounded():
    tr = PathTracker()
    out = run(tr, (20.0, 0.0, 0.0), 15.0)
    jerk = max(norm([(a1 - a0) / DT for a0, a1 in zip(x[2], y[2])]) for x, y in zip(out, out[1:]))
    assert jerk < 2.0 * 4.0            # about w a / e = 2.9 m/s^3; a raw trapezoid would give a / dt


def test_a_new_target_while_moving_turns_without_exceeding_the_limits():
    tr = PathTracker()
    out = run(tr, (30.0, 0.0, 0.0), 5.0)
    out += run(tr, (30.0, 30.0, 0.0), 20.0)
    assert max(norm(v) for _, v, _ in out) <= 4.0 + 1e-9
    assert max(norm(a) for _, _, a in out) <= 2.0 + 1e-9
    assert tr.arrived((30.0, 30.0, 0.0))


def test_stopping_point_is_ahead_along_the_velocity():
    tr = PathTracker()
    run(tr, (100.0, 0.0, 0.0), 5.0)
    stop = tr.stopping_point(2.0)
    assert stop[0] == pytest.approx(tr.pre_pos[0] + 4.0 ** 2 / 4.0)


def test_yaw_takes_the_short_way_round_within_the_rate_limit():
    y = YawTracker(math.radians(170.0))
    target = math.radians(-170.0)
    rates, yaws = [], []
    for _ in range(round(5.0 / DT)):
        y.step(target, math.radians(60.0), math.radians(60.0), DT)
        rates.append(y.rate)
        yaws.append(y.yaw)
    assert y.arrived(target)
    assert min(rates) >= -1e-9                          # only increasing: through 180, not through 0
    assert max(rates) <= math.radians(60.0) + 1e-9
    assert all(abs(a) <= math.pi + 1e-9 for a in yaws)


def test_a_yaw_half_a_turn_away_is_reached_from_either_side_of_pi():
    """wrap_pi (quadsitl_common.rotations) gives +pi at exactly pi: the tie turns one way, and
    the tracker arrives whichever sign the target is written with."""
    for target in (math.pi, -math.pi):
        yt = YawTracker(0.0)
        for _ in range(4000):
            yt.step(target, math.radians(60.0), math.radians(60.0), 0.0025)
        assert yt.arrived(target) and abs(abs(yt.yaw) - math.pi) < 1e-3
