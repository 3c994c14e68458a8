"""Truth log: one row per sensor period, CSV (streamed) or npz (written at close)."""
from __future__ import annotations

import csv
from pathlib import Path

from .plant import Truth

COLUMNS = ("time_s", "n_m", "e_m", "d_m", "vn_m_s", "ve_m_s", "vd_m_s", "qw", "qx", "qy", "qz",
           "roll_rad", "pitch_rad", "yaw_rad", "p_rad_s", "q_rad_s", "r_rad_s",
           "thrust1_n", "thrust2_n", "thrust3_n", "thrust4_n",
           "pwm1_us", "pwm2_us", "pwm3_us", "pwm4_us", "battery_v", "on_ground")


def row(tr: Truth) -> list[float]:
    return [tr.time_us * 1e-6, *tr.pos_ned_m, *tr.vel_ned_m_s, *tr.q_wxyz, *tr.euler_rad,
            *tr.rates_frd_rad_s, *tr.thrust_n, *tr.pwm_us, min(tr.battery_v), float(tr.on_ground)]


class TruthLog:
    def __init__(self, path: str | Path):
        self.path = Path(path)
        if self.path.suffix not in (".csv", ".npz"):
            raise ValueError(f"truth log {self.path}: use a .csv or .npz file name")
        self._rows: list[list[float]] = []
        self._file = None
        if self.path.suffix == ".csv":
            self._file = open(self.path, "w", newline="")
            self._csv = csv.writer(self._file)
            self._csv.writerow(COLUMNS)

    def write(self, tr: Truth) -> None:
        if self._file is not None:
            self._csv.writerow([repr(v) for v in row(tr)])
        else:
            self._rows.append(row(tr))

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        elif self.path.suffix == ".npz":
            import numpy as np
            data = np.array(self._rows, dtype=float).reshape(-1, len(COLUMNS))
            np.savez(self.path, **{c: data[:, i] for i, c in enumerate(COLUMNS)})


def load(path: str | Path) -> dict:
    """Read a truth log back as {column: numpy array}."""
    import numpy as np
    path = Path(path)
    if path.suffix == ".npz":
        with np.load(path) as z:
            return {k: z[k] for k in z.files}
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {c: np.atleast_1d(data[c]) for c in data.dtype.names}
