"""The vehicle's sensor suite: IMU, magnetometer, barometer and GPS, each at its own rate.

The IMU reads every sensor period; the magnetometer and the barometer when their period
is due (between, the last reading is repeated and its HIL_SENSOR bits stay clear); the GPS
delivers a fix when one is due. Every model draws from the plant's one `NoiseSource`, in
this fixed order (accel, gyro, mag, baro, GPS), so a seed gives the same run.
"""
from __future__ import annotations

from .baro import Barometer
from .gps import Gps, GpsFix
from .imu import ImuAxis3
from .mag import Magnetometer, earth_field_ned_gauss
from .noise import NoiseSource

# HIL_SENSOR.fields_updated bits (MAVLink HIL_SENSOR_UPDATED_FLAGS)
ACCEL_BITS, GYRO_BITS, MAG_BITS = 0b111, 0b111 << 3, 0b111 << 6
BARO_BITS = (1 << 9) | (1 << 11) | (1 << 12)   # abs pressure, pressure alt, temperature


class SensorSuite:
    """The sensors of airframe section ``sens`` at ``home`` (lat deg, lon deg, alt m AMSL);
    ``noise_on`` 0.0 makes every reading exact."""

    def __init__(self, sens: dict, home: tuple[float, float, float], noise: NoiseSource,
                 noise_on: float, mag_field_ned_gauss=None) -> None:
        on = noise_on
        self.gyro = ImuAxis3(on * sens["gyro_noise_rad_s"], on * sens["gyro_bias_walk_rad_s_sqrt_s"], noise)
        self.accel = ImuAxis3(on * sens["accel_noise_m_s2"], on * sens["accel_bias_walk_m_s2_sqrt_s"], noise)
        field_ned = mag_field_ned_gauss or earth_field_ned_gauss(home[0], home[1])
        self.mag = Magnetometer(field_ned, on * sens["mag_noise_gauss"], noise)
        self.baro = Barometer(on * sens["baro_noise_pa"], noise)
        self.gps = Gps(sens["gps_rate_hz"], sens["gps_latency_s"], on * sens["gps_horizontal_noise_m"],
                       on * sens["gps_vertical_noise_m"], on * sens["gps_velocity_noise_m_s"],
                       home, noise)
        self.home_alt_m = home[2]
        self.mag_period_us = round(1e6 / sens["mag_rate_hz"])
        self.baro_period_us = round(1e6 / sens["baro_rate_hz"])
        self._next_mag_us = self._next_baro_us = 0
        self.last_mag = (0.0, 0.0, 0.0)            # field FRD [gauss]
        self.last_baro = (0.0, 0.0, 0.0)           # pressure hPa, pressure altitude m, temperature C

    def sample(self, time_us: int, dt_s: float, specific_force_frd_m_s2, rates_frd_rad_s, q_wxyz,
               pos_ned_m, vel_ned_m_s):
        """(accel, gyro, fields_updated, GPS fix or None) of the truth at `time_us`; the mag and
        baro readings are then `last_mag` / `last_baro`. Call exactly once per sensor period."""
        accel = self.accel.sample(specific_force_frd_m_s2, dt_s)
        gyro = self.gyro.sample(rates_frd_rad_s, dt_s)
        fields = ACCEL_BITS | GYRO_BITS
        if time_us >= self._next_mag_us:
            self._next_mag_us += self.mag_period_us
            self.last_mag = self.mag.sample(q_wxyz)
            fields |= MAG_BITS
        if time_us >= self._next_baro_us:
            self._next_baro_us += self.baro_period_us
            self.last_baro = self.baro.sample(self.home_alt_m - pos_ned_m[2])
            fields |= BARO_BITS
        t_s = time_us * 1e-6
        gps = self.gps
        fix: GpsFix | None = gps.step(t_s, pos_ned_m, vel_ned_m_s) if t_s + 1e-9 >= gps.next_due_s else None
        return accel, gyro, fields, fix
