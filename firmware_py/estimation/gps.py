"""GPS channel of the estimator: the delayed fix against the estimate of its instant.

The fix describes ``gps_delay_s`` ago, so it is compared with the delay line's state of that
tick (``nav.DelayLine``) and the correction is applied to the current state: gains ``nav_h.M``
per horizontal axis, preceded after a reset by the start-up gains ``nav_h_startup``. An
innovation gate refuses outliers (PX4's test ratios: innovation^2 / gate^2 / variance, > 1
rejected); repeated rejections, or a fix after horizontal aiding was lost, reset the
horizontal state to the fix. With the barometer fresh, GPS height refines the origin's
altitude (z stays barometric); with it silent, GPS height and vertical speed correct the
down channel (``nav_v_gps.M``).
"""
from __future__ import annotations

import math

from .baro import BaroChannel
from .design import EstimatorConfig
from .gains import TickGains
from .nav import DelayLine, NavState
from .origin import NedOrigin


class GpsChannel:
    def __init__(self, gains: TickGains, cfg: EstimatorConfig):
        self._g = gains
        self._cfg = cfg
        self.last_us: int | None = None     # last fix used (or reset to)
        self.pos_test_ratio = 0.0           # of the last fix (ESTIMATOR_STATUS)
        self.vel_test_ratio = 0.0
        self.rejected = 0                   # fixes refused by the gate (total)
        self.resets = 0                     # horizontal resets after repeated rejections
        self._consecutive_rejects = 0
        self._h_fixes = 0                   # fixes used since the last horizontal reset

    def aided(self, t_us: int) -> bool:
        return self.last_us is not None and t_us - self.last_us <= self._g.gps_timeout_us

    def update(self, gps, t_us: int, nav: NavState, line: DelayLine, origin: NedOrigin,
               baro: BaroChannel) -> None:
        cfg, g = self._cfg, self._g
        if gps.fix_type < cfg.gps_min_fix_type or not (gps.eph_m <= cfg.gps_max_eph_m):
            return
        vel = gps.vel_ned_m_s
        if not math.isfinite(gps.lat_deg + gps.lon_deg + gps.alt_amsl_m + vel[0] + vel[1] + vel[2]):
            return
        pn0, pe0, pd0, vn0, ve0, vd0 = line.delayed(nav)
        c = line.corr
        if origin.lla is None:
            # origin at the fix; height continuous with the barometric height so far
            origin.lla = (gps.lat_deg, gps.lon_deg, gps.alt_amsl_m + pd0)
            self._reset_horizontal(nav, c, 0.0, 0.0, vel, pn0, pe0, vn0, ve0)
            self.last_us = t_us
            return
        n, e, d = origin.to_ned(gps.lat_deg, gps.lon_deg, gps.alt_amsl_m)
        en, ee = n - pn0, e - pe0
        evn, eve = vel[0] - vn0, vel[1] - ve0
        sig = max(cfg.gps_pos_noise_m, gps.eph_m)
        gate_pos2 = g.gate2 * (g.p_prior_pos + sig * sig)
        gate_vel2 = g.gate_vel2
        # innovation test ratios as PX4 reports them (innovation^2 / gate^2 / variance; > 1 rejected)
        self.pos_test_ratio = max(en * en, ee * ee) / gate_pos2
        self.vel_test_ratio = max(evn * evn, eve * eve) / gate_vel2
        if (en * en > gate_pos2 or ee * ee > gate_pos2
                or evn * evn > gate_vel2 or eve * eve > gate_vel2):
            self.rejected += 1
            self._consecutive_rejects += 1
            if (self._consecutive_rejects >= cfg.gps_reset_after_rejects
                    or not self.aided(t_us)):
                self._reset_horizontal(nav, c, n, e, vel, pn0, pe0, vn0, ve0)
                self.resets += 1
                self._consecutive_rejects = 0
                self.last_us = t_us
            return
        self._consecutive_rejects = 0
        self.last_us = t_us
        # start-up gains since the last reset (time-varying Kalman), then the dlqe gain
        sched = g.m_h_startup
        k = self._h_fixes
        (k00, k01), (k10, k11), (k20, k21) = sched[k if k < len(sched) else -1]
        self._h_fixes = k + 1
        dpn, dvn, dbn = k00 * en + k01 * evn, k10 * en + k11 * evn, k20 * en + k21 * evn
        dpe, dve, dbe = k00 * ee + k01 * eve, k10 * ee + k11 * eve, k20 * ee + k21 * eve
        nav.pn += dpn; nav.vn += dvn; nav.bn += dbn
        nav.pe += dpe; nav.ve += dve; nav.be += dbe
        c[0] += dpn; c[1] += dpe; c[3] += dvn; c[4] += dve
        # height: with the barometer, z stays barometric (relative to the start) and GPS
        # height refines the origin's altitude (the datum of z = 0); without it, GPS height
        # and vertical speed correct the down channel directly
        ed = d - pd0
        if baro.fresh(t_us):
            origin.refine_alt(ed, g.m_off_startup)
        else:
            evd = vel[2] - vd0
            (k00, k01), (k10, k11), (k20, k21) = g.m_vgps
            dp, dv = k00 * ed + k01 * evd, k10 * ed + k11 * evd
            nav.pd += dp; nav.vd += dv; nav.bd += k20 * ed + k21 * evd
            c[2] += dp; c[5] += dv

    def _reset_horizontal(self, nav: NavState, c: list, n: float, e: float, vel, pn0: float,
                          pe0: float, vn0: float, ve0: float) -> None:
        """Put the delayed estimate on the fix; keep the motion since then."""
        dpn, dpe = n - pn0, e - pe0
        dvn, dve = vel[0] - vn0, vel[1] - ve0
        nav.pn += dpn; nav.pe += dpe; nav.vn += dvn; nav.ve += dve
        c[0] += dpn; c[1] += dpe; c[3] += dvn; c[4] += dve
        nav.bn = nav.be = 0.0
        self._h_fixes = 0                       # start-up gains again
