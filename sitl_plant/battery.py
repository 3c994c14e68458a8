"""3S LiPo packs (Velosa 2011 section 6.2.6: one pack per motor, or one shared).

Open-circuit voltage per cell from state of charge (a typical LiPo curve from
4.20 V full to the 3.3 V cutoff), minus the sag across the internal resistance.
A pack whose charge is spent (open-circuit voltage down to the cutoff) is empty and
its ESCs stop; judging by the open-circuit rather than the loaded voltage keeps a
hard-pulled pack from chattering on and off.
"""
from __future__ import annotations

from bisect import bisect_left

# state of charge [-] -> open-circuit cell voltage [V]; typical LiPo discharge curve,
# flat near the 3.7 V nominal, ending at the 3.3 V/cell cutoff.
_SOC = (0.0, 0.05, 0.10, 0.20, 0.30, 0.40, 0.50, 0.60, 0.70, 0.80, 0.90, 1.0)
_OCV = (3.30, 3.55, 3.68, 3.73, 3.77, 3.80, 3.84, 3.88, 3.94, 4.00, 4.08, 4.20)


def cell_ocv_v(soc: float) -> float:
    s = 0.0 if 0.0 > soc else soc                # min(max(soc, 0.0), 1.0) without the calls
    s = 1.0 if 1.0 < s else s
    i = bisect_left(_SOC, s)
    if i == 0:
        return _OCV[0]
    s0, s1, v0, v1 = _SOC[i - 1], _SOC[i], _OCV[i - 1], _OCV[i]
    return v0 + (v1 - v0) * (s - s0) / (s1 - s0)


class LipoPack:
    def __init__(self, cells: int, capacity_mah: float, internal_resistance_ohm: float,
                 cutoff_cell_v: float, soc: float = 1.0):
        self.cells = cells
        self.capacity_c = capacity_mah * 3.6   # coulombs
        self.r_ohm = internal_resistance_ohm
        self.cutoff_v = cutoff_cell_v * cells
        self.soc = soc
        self.current_a = 0.0
        self.consumed_mah = 0.0

    @property
    def soc(self) -> float:
        """State of charge [0, 1]."""
        return self._soc

    @soc.setter
    def soc(self, value: float) -> None:
        self._soc = value
        self.open_circuit_v = self.cells * cell_ocv_v(value)   # cached: read every period

    @property
    def voltage_v(self) -> float:
        """Terminal voltage under the last current drawn."""
        v = self.open_circuit_v - self.current_a * self.r_ohm
        return 0.0 if 0.0 > v else v          # max(v, 0.0) without the call

    @property
    def empty(self) -> bool:
        return self._soc <= 0.0

    def draw(self, power_w: float, dt_s: float) -> None:
        """Draw electrical power for dt. Current solves P = (E - I R) I (lower root)."""
        e, r, soc = self.open_circuit_v, self.r_ohm, self._soc
        if power_w <= 0.0 or soc <= 0.0:
            i = 0.0
        elif r <= 0.0:
            i = power_w / e
        else:
            disc = e * e - 4.0 * r * power_w
            # past the pack's maximum power point: it delivers what it can
            i = (e - disc ** 0.5) / (2.0 * r) if disc > 0.0 else e / (2.0 * r)
        self.current_a = i
        soc -= i * dt_s / self.capacity_c
        soc = 0.0 if 0.0 > soc else soc
        self._soc = soc                                        # the setter, inlined
        self.open_circuit_v = self.cells * cell_ocv_v(soc)
        self.consumed_mah += i * dt_s / 3.6
