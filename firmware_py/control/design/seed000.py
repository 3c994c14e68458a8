"""Linear compensators of seed 000 (Cardoso 2020, sec. 5.1.2-5.1.6) by the root locus, pure maths.

The linearised plant of every channel is a double integrator (eq. 5.11-5.12): an Euler angle
from its torque (phi'' = tau_x / Ixx) and a position from its acceleration (X'' = -g theta,
Y'' = g phi, Z'' = u1 / m). Each compensator here is designed for the *normalised* plant 1/s^2
(the law multiplies by I, or turns the virtual acceleration into an attitude, exactly), so one
C(s) serves the three angles and one the three positions, as in the seed (eq. 5.38-5.39).

Specification (sec. 5.1.2): a rotational step of ``att_step_deg`` (25 deg) must rise at no more
than ``rate_max_deg_s`` (75 deg/s, half the gimbal's speed): t_r = 0.8 step / rate_max (eq. 5.21),
w_n = 1.8 / t_r (5.22), zeta from the overshoot (5.18 = 5.23), s_o = -zeta w_n + j w_n sqrt(1 -
zeta^2). The seed rounds this to -4 +- j5.4575 (ours: -3.991 +- j5.444). The translational loop
is ``slow_ratio`` (10) times slower: s_o / 10 (sec. 5.1.2, fig. 5.4).

Angle condition (eq. 5.30-5.32): the double pole at the origin contributes 2 arg(s_o), so the
compensator must add psi_av = 2 arg(s_o) - 180 deg (72.48 deg, eq. 5.33), or 3 arg(s_o) - 180 with
an integrator (198.71 deg, 5.34). A zero at -z seen from s_o at angle a satisfies
tan(a) = w_d / (z - sigma), so z = sigma + w_d / tan(a) (eq. 5.36, 5.43-5.44, 5.49 in the seed's
sign convention: its "z = -5.7230" is the location, the compensator K(s + 5.7230)).

Compensators, C(s) = gain prod(s + z_i) / (s^I prod(s + p_j)), gains from |C(s_o) / s_o^2| = 1:
  PD (5.35-5.37): one zero at the angle psi_av: z = 5.723, K = 8.
  lead (5.40-5.45), bisector method: arg(s_o + p) = (arg s_o - psi_av) / 2,
      arg(s_o + z) = (arg s_o + psi_av) / 2: z = 3.1006, p = 14.766, K = 99.92.
  PID (5.48-5.50): a double zero, each giving psi_int / 2: z = 3.1, K = 10.126; made realisable
      (5.53-5.55) by a pole at p = ``pid_pole_mult`` z (31) with gain K p, so that C(s) ~ K (s+z)^2/s
      well below p.
  pid-opt (5.56): the seed's simulation-tuned K (s + z1)(s + z2) / (s (s + p)), given.

Time scaling (translational = rotational a = slow_ratio times slower): L'(s) = L(a s) puts every
closed-loop pole at 1/a of the original. With L = C / s^2, C'(s) = C(a s) / a^2 =
gain a^(n_z - n_p - I - 2) prod(s + z/a) / (s^I prod(s + p/a)): the gain is divided by a for PD
(1 zero: 8 -> 0.8, eq. 5.39) and by a^2 for the lead (99.92 -> 0.999, 5.47) and the realisable PID
(10.126 x 31 -> 1.01 x 3.1, 5.55).
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np

from ..siso import lag_coeffs

KINDS = ("pd", "lead", "pid", "pid-opt")
PIDO_SEED = (153.27, 2.238, 0.09211, 10.53)           # eq. 5.56: K, z1, z2, p (rotational)
LABELS = {"pd": ("PD", 3), "lead": ("lead", 4), "pid": ("PID (double zero)", 5),
          "pid-opt": ("PID (simulation-tuned)", 6)}   # name and CTRL_TYPE for messages


@dataclass(frozen=True)
class LoopSpec:
    """Seed 000 sec. 5.1.2: the rotational step response and the translational slow-down."""
    rate_max_deg_s: float = 75.0       # eq. 5.21: half the gimbal's 150 deg/s
    att_step_deg: float = 25.0         # the largest attitude step
    overshoot: float = 0.10            # fraction (eq. 5.18, 5.23)
    slow_ratio: float = 10.0           # translational poles = rotational / slow_ratio


def damping_ratio(overshoot: float) -> float:
    """zeta from the percent overshoot as a fraction (seed 000 eq. 5.18)."""
    lg = math.log(overshoot)
    return -lg / math.sqrt(math.pi ** 2 + lg ** 2)


def dominant_pole(spec: LoopSpec) -> complex:
    """The rotational closed-loop pole s_o in the upper half plane (eq. 5.13-5.23)."""
    for name in ("rate_max_deg_s", "att_step_deg", "slow_ratio"):
        v = getattr(spec, name)
        if not (math.isfinite(v) and v > 0.0):
            raise ValueError(f"{name} must be positive and finite, got {v!r}")
    if not (0.0 < spec.overshoot < 1.0):
        raise ValueError(f"overshoot must be a fraction in (0, 1), got {spec.overshoot!r}")
    t_r = 0.8 * spec.att_step_deg / spec.rate_max_deg_s            # eq. 5.21
    w_n = 1.8 / t_r                                                # eq. 5.22
    zeta = damping_ratio(spec.overshoot)                           # eq. 5.23
    return complex(-zeta * w_n, w_n * math.sqrt(1.0 - zeta * zeta))


def phase_lead_deg(s_o: complex, integrator: bool = False) -> float:
    """Phase the compensator must add at s_o for 1/s^2 (eq. 5.32), or 1/s^3 with its integrator."""
    n = 3 if integrator else 2
    return n * math.degrees(cmath.phase(s_o)) - 180.0


def zero_at_angle(s_o: complex, angle_deg: float) -> float:
    """z > 0 such that arg(s_o + z) = angle (eq. 5.36, 5.43, 5.44): z = sigma + w_d / tan(angle)."""
    return -s_o.real + s_o.imag / math.tan(math.radians(angle_deg))


class PartialFractions(NamedTuple):
    """C(s) = derivative s + direct + sum residue / (s + pole) + integral / s."""
    derivative: float
    direct: float
    lags: tuple[tuple[float, float], ...]     # (pole, residue)
    integral: float


class RateForm(NamedTuple):
    """C(s) = proportional + integral / s + derivative s + sum gain s / (s + pole), the last
    terms fed the rate e' (see ``siso``)."""
    proportional: float
    integral: float
    derivative: float
    lags: tuple[tuple[float, float], ...]     # (pole, gain on the lagged rate)


@dataclass(frozen=True)
class Compensator:
    """C(s) = gain prod(s + z) / (s^integrator prod(s + p)) for the normalised plant 1/s^2;
    zeros and poles as positive rates [rad/s] (the seed's (s + z))."""
    kind: str
    gain: float
    zeros: tuple[float, ...]
    poles: tuple[float, ...]
    integrator: bool

    def scaled(self, a: float) -> "Compensator":
        """The same loop ``a`` times slower (see the module docstring for the gain's power)."""
        power = len(self.zeros) - len(self.poles) - int(self.integrator) - 2
        return replace(self, gain=self.gain * a ** power,
                       zeros=tuple(z / a for z in self.zeros), poles=tuple(p / a for p in self.poles))

    def at(self, s: complex) -> complex:
        v = complex(self.gain)
        for z in self.zeros:
            v *= s + z
        for p in self.poles:
            v /= s + p
        return v / s if self.integrator else v

    def tf(self) -> tuple[np.ndarray, np.ndarray]:
        """Numerator and denominator coefficients (highest power first)."""
        num = self.gain * np.poly([-z for z in self.zeros]) if self.zeros else np.array([self.gain])
        den = np.poly([-p for p in self.poles] + ([0.0] if self.integrator else []))
        return np.atleast_1d(num), np.atleast_1d(den)

    def partial_fractions(self) -> PartialFractions:
        """Residues at the simple poles; at most one more zero than poles (PD)."""
        num, den = self.tf()
        if len(num) > len(den) + 1:
            raise ValueError(f"{self.kind}: more than one zero beyond its poles")
        q, r = np.polydiv(num, den) if len(num) >= len(den) else (np.array([0.0]), num)
        q = np.concatenate([np.zeros(2 - len(q)), q])            # [derivative, direct]
        dden = np.polyder(den)
        lags = tuple((p, float(np.polyval(r, -p) / np.polyval(dden, -p))) for p in self.poles)
        integral = float(np.polyval(r, 0.0) / np.polyval(dden, 0.0)) if self.integrator else 0.0
        return PartialFractions(float(q[0]), float(q[1]), lags, integral)

    def rate_form(self) -> RateForm:
        """c / (s + p) = c / p - (c / p) s / (s + p): the lags move onto the rate."""
        pf = self.partial_fractions()
        prop = pf.direct + sum(c / p for p, c in pf.lags)
        return RateForm(prop, pf.integral, pf.derivative, tuple((p, -c / p) for p, c in pf.lags))


def _gain_at(s_o: complex, zeros, poles, integrator: bool) -> float:
    """K from the gain condition |K C0(s_o) / s_o^2| = 1 (eq. 5.31, 5.37)."""
    unit = Compensator("", 1.0, tuple(zeros), tuple(poles), integrator)
    return abs(s_o * s_o / unit.at(s_o))


def design_compensator(kind: str, spec: LoopSpec = LoopSpec(), *, pid_pole_mult: float = 10.0,
                       pid_opt: tuple[float, float, float, float] = PIDO_SEED) -> Compensator:
    """The rotational compensator ``kind`` (one of KINDS) for the spec; ValueError if unbuildable."""
    if kind not in KINDS:
        raise ValueError(f"unknown compensator {kind!r}; choose one of {', '.join(KINDS)}")
    if kind == "pid-opt":
        k, z1, z2, p = (float(v) for v in pid_opt)
        c = Compensator(kind, k, (z1, z2), (p,), True)
        _check(c)
        return c
    s_o = dominant_pole(spec)
    arg_deg = math.degrees(cmath.phase(s_o))
    if kind == "pd":
        psi = phase_lead_deg(s_o)
        if not 0.0 < psi < 180.0:
            raise ValueError(f"PD: one zero cannot add {psi:.1f} deg at s_o")
        zeros, poles = (zero_at_angle(s_o, psi),), ()
    elif kind == "lead":
        psi = phase_lead_deg(s_o)
        ang_p = (arg_deg - psi) / 2.0                              # eq. 5.41
        ang_z = (arg_deg + psi) / 2.0                              # eq. 5.42
        if ang_p <= 0.0:
            raise ValueError(f"lead: {psi:.1f} deg is more than a lead can add at s_o")
        zeros, poles = (zero_at_angle(s_o, ang_z),), (zero_at_angle(s_o, ang_p),)
    else:                                                          # pid, double zero
        psi = phase_lead_deg(s_o, integrator=True)
        z = zero_at_angle(s_o, psi / 2.0)                          # eq. 5.49: each zero half
        zeros, poles = (z, z), ()
    k = _gain_at(s_o, zeros, poles, kind == "pid")
    if kind == "pid":                                              # eq. 5.53-5.55
        if not (math.isfinite(pid_pole_mult) and pid_pole_mult > 1.0):
            raise ValueError(f"PID pole multiple must be > 1, got {pid_pole_mult!r}")
        p = pid_pole_mult * zeros[0]
        c = Compensator(kind, k * p, zeros, (p,), True)
    else:
        c = Compensator(kind, k, zeros, poles, False)
    _check(c)
    return c


def _check(c: Compensator) -> None:
    label = LABELS.get(c.kind, (c.kind, -1))[0]
    for name, vals in (("gain", (c.gain,)), ("zero", c.zeros), ("pole", c.poles)):
        for v in vals:
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{label}: {name} must be positive and finite, got {v!r}")
    if c.kind == "lead" and not c.poles[0] > c.zeros[0]:
        raise ValueError(f"{label}: the pole ({c.poles[0]:g}) must lie beyond the zero "
                         f"({c.zeros[0]:g}) for a phase lead")
    if len(set(c.poles + ((0.0,) if c.integrator else ()))) != len(c.poles) + int(c.integrator):
        raise ValueError(f"{label}: repeated poles")


@dataclass(frozen=True)
class CascadeDesign:
    """The inner (attitude, rotational) and outer (position) compensators of one law."""
    kind: str
    attitude: Compensator
    position: Compensator


def design_cascade(kind: str, spec: LoopSpec = LoopSpec(), *, pid_pole_mult: float = 10.0,
                   pid_opt: tuple[float, float, float, float] = PIDO_SEED) -> CascadeDesign:
    att = design_compensator(kind, spec, pid_pole_mult=pid_pole_mult, pid_opt=pid_opt)
    return CascadeDesign(kind, att, att.scaled(spec.slow_ratio))


# ---------------------------------------------------------------- the loops as flown
def _discrete_comp(c: Compensator, dt: float):
    """The sampled compensator exactly as ``siso.SisoSection`` runs it: states x (lags, then the
    integrator), x+ = ac x + b_e e + b_de e', u = cc x + prop e + kd e'."""
    rf = c.rate_form()
    n = len(rf.lags) + int(c.integrator)
    ac, b_e, b_de, cc = np.zeros((n, n)), np.zeros(n), np.zeros(n), np.zeros(n)
    for i, (p, gain) in enumerate(rf.lags):
        ac[i, i], b_de[i] = lag_coeffs(p, dt)
        cc[i] = gain
    if c.integrator:
        ac[-1, -1], b_e[-1], cc[-1] = 1.0, dt, rf.integral
    return ac, b_e, b_de, cc, rf.proportional, rf.derivative


def _max_abs_eig(m: np.ndarray) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(m))))


def _closed_loop(ap, bp, loops, n_plant: int, dt: float) -> np.ndarray:
    """x+ = M x for the plant (ap, bp: input u of the innermost loop) and the chain of loops,
    outermost first: (compensator, index of its measured output, index of its measured rate);
    each loop's reference is the previous loop's output (the outermost's is 0) and its
    reference rate is taken as 0 (the law has none for a computed reference)."""
    comps = [_discrete_comp(c, dt) for c, _, _ in loops]
    sizes = [len(cc) for _, _, _, cc, _, _ in comps]
    n = n_plant + sum(sizes)
    m = np.zeros((n, n))
    ref = np.zeros(n)                              # the outermost reference: 0
    start = n_plant
    for (ac, b_e, b_de, cc, prop, kd), (_, iy, idy), size in zip(comps, loops, sizes):
        sl = slice(start, start + size)
        e = ref.copy(); e[iy] -= 1.0
        de = np.zeros(n); de[idy] = -1.0
        out = prop * e + kd * de
        out[sl] += cc
        m[sl, :] = np.outer(b_e, e) + np.outer(b_de, de)
        m[sl, sl] += ac
        ref = out
        start += size
    m[:n_plant, :n_plant] = ap
    m[:n_plant, :] += np.outer(bp, ref)
    return m



def attitude_loop_radius(c: Compensator, dt: float) -> float:
    """max |z| of the sampled attitude loop C(s)/s^2 (ZOH plant; rates measured)."""
    ap = np.array([[1.0, dt], [0.0, 1.0]])
    bp = np.array([dt * dt / 2.0, dt])
    return _max_abs_eig(_closed_loop(ap, bp, [(c, 0, 1)], 2, dt))


def position_loop_radius(design: CascadeDesign, dt: float) -> float:
    """max |z| of the sampled cascade: position p'' = y_a (the attitude in acceleration units,
    the law's exact inversion), y_a'' = u; the outer loop on p (rate: the measured velocity),
    the inner on v - y_a (rate: the measured attitude rate, the reference's rate taken as 0)."""
    ap = np.array([[1.0, dt, dt ** 2 / 2, dt ** 3 / 6], [0.0, 1.0, dt, dt ** 2 / 2],
                   [0.0, 0.0, 1.0, dt], [0.0, 0.0, 0.0, 1.0]])
    bp = np.array([dt ** 4 / 24, dt ** 3 / 6, dt ** 2 / 2, dt])
    return _max_abs_eig(_closed_loop(ap, bp, [(design.position, 0, 1), (design.attitude, 2, 3)], 4, dt))


def cascade_problem(design: CascadeDesign, dt_s: float) -> str | None:
    """Why this cascade cannot fly at the loop period dt_s, or None: bad numbers, or a sampled
    closed loop (attitude alone, then the whole cascade) with a pole on or outside |z| = 1."""
    label, ctrl_type = LABELS.get(design.kind, (design.kind, -1))
    who = f"{label} (CTRL_TYPE {ctrl_type})"
    if not (math.isfinite(dt_s) and dt_s > 0.0):
        return f"{who}: loop period must be positive, got {dt_s!r}"
    for loop, c in (("attitude", design.attitude), ("position", design.position)):
        try:
            _check(c)
        except ValueError as exc:
            return f"{who}: {loop} loop: {str(exc).split(': ', 1)[-1]}"
    hz = f"{1.0 / dt_s:.0f} Hz"
    r = attitude_loop_radius(design.attitude, dt_s)
    if not r < 1.0:
        return f"{who}: attitude loop unstable at {hz} (|z| = {r:.5f})"
    r = position_loop_radius(design, dt_s)
    if not r < 1.0:
        return f"{who}: position loop unstable at {hz} (|z| = {r:.5f})"
    return None
