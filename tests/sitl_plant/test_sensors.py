"""Sensors: at-rest means, configured noise levels, seeded repeatability, rates and bits."""
import math

import numpy as np
import pytest

from sitl_plant import airframes
from sitl_plant.environment.atmosphere import pressure_pa
from sitl_plant.plant import Plant
from sitl_plant.sensors.suite import ACCEL_BITS, BARO_BITS, GYRO_BITS, MAG_BITS

NO_BIAS = {"sensors.gyro_bias_walk_rad_s_sqrt_s": 0.0, "sensors.accel_bias_walk_m_s2_sqrt_s": 0.0}


def collect(plant, n):
    out = []
    for _ in range(n):
        out.append(plant.sample())
        plant.advance([1000] * 4)
    return out


def test_accelerometer_at_rest_reads_minus_g_down():
    p = Plant("savs", seed=3)
    acc = np.array([s.accel_frd_m_s2 for s in collect(p, 4000)])
    assert np.allclose(acc.mean(axis=0), [0, 0, -9.80665], atol=0.02)


def test_noise_standard_deviations_match_the_airframe_within_5_percent():
    af = airframes.load("savs", NO_BIAS)
    cfg = af["sensors"]
    p = Plant(af, seed=11)
    samples = collect(p, 16000)
    acc = np.array([s.accel_frd_m_s2 for s in samples])
    gyro = np.array([s.gyro_frd_rad_s for s in samples])
    mag = np.array([s.mag_frd_gauss for s in samples if s.fields_updated & MAG_BITS])
    baro = np.array([s.pressure_hpa for s in samples if s.fields_updated & BARO_BITS]) * 100
    fixes = [s.gps for s in samples if s.gps is not None]
    gps_n = np.array([math.radians(f.lat_deg - p.home[0]) * 6378137.0 for f in fixes])
    gps_alt = np.array([f.alt_m for f in fixes])
    gps_vn = np.array([f.vel_ned_m_s[0] for f in fixes])
    for measured, want in [(acc.std(axis=0), cfg["accel_noise_m_s2"]),
                           (gyro.std(axis=0), cfg["gyro_noise_rad_s"]),
                           (mag.std(axis=0), cfg["mag_noise_gauss"]),
                           (baro.std(), cfg["baro_noise_pa"]),
                           (gps_n.std(), cfg["gps_horizontal_noise_m"]),
                           (gps_alt.std(), cfg["gps_vertical_noise_m"]),
                           (gps_vn.std(), cfg["gps_velocity_noise_m_s"])]:
        assert np.all(np.abs(np.atleast_1d(measured) / want - 1) < 0.05 + 3 / math.sqrt(2 * len(fixes)))
    # the strict 5 % for the fast sensors (enough samples for it)
    assert np.all(np.abs(acc.std(axis=0) / cfg["accel_noise_m_s2"] - 1) < 0.05)
    assert np.all(np.abs(gyro.std(axis=0) / cfg["gyro_noise_rad_s"] - 1) < 0.05)
    assert np.all(np.abs(mag.std(axis=0) / cfg["mag_noise_gauss"] - 1) < 0.05)
    assert abs(baro.std() / cfg["baro_noise_pa"] - 1) < 0.05


def test_same_seed_same_samples_other_seed_other_samples():
    a = [s.accel_frd_m_s2 + s.gyro_frd_rad_s for s in collect(Plant("savs", seed=5), 500)]
    b = [s.accel_frd_m_s2 + s.gyro_frd_rad_s for s in collect(Plant("savs", seed=5), 500)]
    c = [s.accel_frd_m_s2 + s.gyro_frd_rad_s for s in collect(Plant("savs", seed=6), 500)]
    assert a == b
    assert a != c


def test_noise_switch_gives_truth():
    s = collect(Plant("savs", sensor_noise=False), 2)[-1]
    assert s.accel_frd_m_s2 == pytest.approx((0, 0, -9.80665), abs=1e-12)
    assert s.gyro_frd_rad_s == (0.0, 0.0, 0.0)
    assert s.pressure_hpa * 100 == pytest.approx(pressure_pa(1172.0))


def test_barometer_follows_the_isa():
    assert pressure_pa(0.0) == pytest.approx(101325.0)
    assert pressure_pa(1172.0) == pytest.approx(88013, rel=2e-4)   # ISA table, 1172 m


def test_magnetometer_points_to_magnetic_north_at_home():
    s = collect(Plant("savs", sensor_noise=False), 1)[0]
    bx, by, bz = s.mag_frd_gauss
    assert math.degrees(math.atan2(by, bx)) == pytest.approx(-21.9, abs=0.5)   # declination 21.9 deg W
    assert 0.2 < math.sqrt(bx * bx + by * by + bz * bz) < 0.25


def test_fields_updated_bits_follow_each_sensor_rate():
    samples = collect(Plant("savs"), 400)          # 1 s at 400 Hz
    assert all(s.fields_updated & (ACCEL_BITS | GYRO_BITS) == ACCEL_BITS | GYRO_BITS for s in samples)
    assert sum(1 for s in samples if s.fields_updated & MAG_BITS == MAG_BITS) == 100
    assert sum(1 for s in samples if s.fields_updated & BARO_BITS == BARO_BITS) == 50
    fixes = [(s.time_us, s.gps) for s in samples if s.gps is not None]
    assert len(fixes) == 9                         # 10 Hz, the first one 100 ms late
    for t_us, fix in fixes:
        assert t_us * 1e-6 - fix.measured_at_s == pytest.approx(0.1)


def test_gps_latency_shows_in_a_moving_vehicle():
    p = Plant("savs", sensor_noise=False)
    for _ in range(600):                           # climb
        s = p.sample()
        p.advance([1650] * 4)
        if s.gps is not None and s.time_us > 1_000_000:
            assert s.gps.alt_m < p.home[2] - s.truth.pos_ned_m[2]   # reports where it was


def test_a_block_of_normals_is_the_same_deviates_one_at_a_time():
    from sitl_plant.sensors.noise import NoiseSource
    one, block = NoiseSource(4), NoiseSource(4)
    singles = [one.gauss() for _ in range(3 * 8192 + 5)]
    got = []
    while len(got) < len(singles):           # straddles the block refills too
        got += block.normals(7) if len(singles) - len(got) >= 7 else [block.gauss()]
    assert got == singles


def test_gps_called_only_when_due_gives_the_fixes_of_every_period():
    from sitl_plant.sensors.gps import Gps
    from sitl_plant.sensors.noise import NoiseSource
    every = Gps(10.0, 0.1, 0.05, 0.1, 0.05, (-15.7939, -47.8828, 1172.0), NoiseSource(2))
    gated = Gps(10.0, 0.1, 0.05, 0.1, 0.05, (-15.7939, -47.8828, 1172.0), NoiseSource(2))
    for k in range(2000):
        t = k * 0.0025
        pos, vel = (0.01 * k, -0.02 * k, -3.0), (4.0, -8.0, 0.0)
        want = every.step(t, pos, vel)
        got = gated.step(t, pos, vel) if t + 1e-9 >= gated.next_due_s else None
        assert got == want
