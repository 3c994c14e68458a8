"""The seed 001 gain designs (Velosa 2011, ch. IV), each returning a ``Design``.

All laws are u = u_eq - K (x - x_eq) on the linear model x~' = A x~ + B u~ (eq. 4.15):

* ``lqr``: K = R^-1 B'P, P from the CARE A'P + PA - PBR^-1B'P + Q = 0 (eq. 4.3-4.4), Q given
  (e.g. eq. 6.31) or found by pole assignment (``pole_assignment_q``, eq. 4.23-4.31);
  R by Bryson, R = diag(1/u_max^2) (eq. 4.17).
* ``elkrief``: lambda* > max(max row sum, max column sum of |A|) (eq. 4.33; the seed takes
  that maximum + 1), A^ = -(A + lambda* I), A^P + PA^' = -BB' (eq. 4.34-4.35), K = B'P^-1
  (eq. 4.36). Every closed-loop pole then has Re < -lambda*.
* ``bar_shalom``: K = M B'P^-1 with Elkrief's P and M = diag(m_i), 0 < m_i <= 1 (eq. 4.37-4.38).
* ``batz_kleinman``: K = B'P(tau)^-1, P(tau) = int_0^tau e^-At BB' e^-A't dt (eq. 4.39-4.41),
  computed exactly with one matrix exponential (Van Loan 1978) instead of Simpson's rule.
* ``gramian``: the controllability Gramian law (eq. 4.43-4.44) u(t) = -B' e^A'(t1-t)
  Pc(t1)^-1 (e^A(t1-t0) x0 - x1). ``gramian_transfer`` gives that open-loop law; ``gramian``
  gives its feedback form, re-planned from the current state over a horizon T, which is
  K = B' e^A'T Pc(T)^-1 e^AT (= Batz-Kleinman with tau = T, checked in the tests).
* ``dlqr``: ``control.dlqr`` on the model discretised (zero-order hold) at the loop period,
  weights by Bryson from physical maxima; poles reported as s = ln(z)/dt.

Each result says which equation was solved and its relative residual.
"""
from __future__ import annotations

from typing import NamedTuple, Sequence

import numpy as np

from ..linearize import zoh
from .models import LinearModel

POLE_TOL = 0.01             # pole assignment: worst relative pole error accepted
ELKRIEF_MARGIN = 1.0          # sec. 6.2.5: lambda* = max(mu_bar, mu_under) + 1


class Design(NamedTuple):
    K: np.ndarray             # (m, n)
    poles: np.ndarray         # closed-loop eigenvalues, s-plane (discrete: ln(z)/dt)
    solved: str               # the equation solved
    residual: float           # its relative residual
    P: np.ndarray             # the solution matrix (CARE, Lyapunov, Gramian, DARE)
    info: dict                # method-specific values (lambda*, tau, M, Q, R, dt, z poles)


def _rel(res: np.ndarray, *scale: np.ndarray) -> float:
    return float(np.linalg.norm(res) / max(max(np.linalg.norm(s) for s in scale), 1e-300))


def closed_loop_poles(A, B, K) -> np.ndarray:
    e = np.linalg.eigvals(np.asarray(A) - np.asarray(B) @ np.asarray(K))
    return e[np.lexsort((e.imag, e.real))]


def bryson(maxima: Sequence[float]) -> np.ndarray:
    """diag(1 / max_i^2) (eq. 4.17)."""
    m = np.asarray(maxima, dtype=float)
    if m.ndim != 1 or not np.all(np.isfinite(m)) or np.any(m <= 0.0):
        raise ValueError(f"Bryson maxima must be positive and finite, got {list(maxima)!r}")
    return np.diag(1.0 / m ** 2)


def _diag(values: Sequence[float], n: int, what: str) -> np.ndarray:
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.size != n or not np.all(np.isfinite(v)) or np.any(v < 0.0):
        raise ValueError(f"{what} needs {n} finite values >= 0, got {list(values)!r}")
    return np.diag(v)


# --------------------------------------------------------------------------- LQR
def lqr(lin: LinearModel, Q, R) -> Design:
    """Continuous LQR, ``control.lqr`` (eq. 4.3-4.4). Q, R: matrices or diagonals."""
    import control
    n, m = lin.B.shape
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    Q = _diag(Q, n, "Q") if Q.ndim == 1 else Q
    R = _diag(R, m, "R") if R.ndim == 1 else R
    if np.any(np.linalg.eigvalsh(R) <= 0.0):
        raise ValueError("R must be positive definite")
    K, P, _ = control.lqr(lin.A, lin.B, Q, R)
    K, P = np.asarray(K), np.asarray(P)
    A, B = lin.A, lin.B
    res = A.T @ P + P @ A - P @ B @ np.linalg.solve(R, B.T) @ P + Q
    return Design(K, closed_loop_poles(A, B, K), "CARE A'P + PA - PBR^-1B'P + Q = 0",
                  _rel(res, Q, A.T @ P), P, {"Q": np.diag(Q).copy(), "R": np.diag(R).copy()})


def pole_assignment_q(lin: LinearModel, poles: Sequence[complex], R, q0=None) -> np.ndarray:
    """The diagonal Q = diag(q_i^2) whose LQR places the closed loop at ``poles`` (sec. 4.2.3.2).

    The stable eigenvalues of the Hamiltonian H(q) = [A, -BR^-1B'; -Q, -A'] (eq. 4.23) are
    the closed-loop poles (eq. 4.24-4.26), so q is found from eq. 4.25, "group I of lambda(H)
    = the specified poles", as the least-squares problem J(q) = sum f_i(q)^2 (eq. 4.31) with
    f_i the distance (log of the modulus, and the imaginary part over the modulus) between
    the i-th stable eigenvalue of H(q) and lambda_i, both sorted. That distance, unlike the raw
    det(lambda_i I - H) of eq. 4.28, is well scaled over poles from 0.1 to 1650 rad/s and
    counts repeated poles. q is searched in log scale from several starts (a globally
    convergent search, as the seed asks). Where the coupled model off hover cannot place a
    repeated pole exactly, the least-squares best is the answer, as eq. 4.31 defines it;
    ValueError when its worst pole is more than POLE_TOL (relative) from the specified one.
    """
    from scipy.optimize import least_squares
    A, B = lin.A, lin.B
    n, m = B.shape
    lam = np.asarray(poles, dtype=complex).reshape(-1)
    if lam.size != n or np.any(lam.real >= 0.0):
        raise ValueError(f"pole assignment needs {n} poles with negative real parts")
    R = np.asarray(R, dtype=float)
    R = _diag(R, m, "R") if R.ndim == 1 else R
    BRB = B @ np.linalg.solve(R, B.T)
    order = lambda z: z[np.lexsort((z.imag, np.abs(z)))]      # noqa: E731
    want = order(lam)

    def hamiltonian(q):
        return np.block([[A, -BRB], [-np.diag(q), -A.T]])

    def f(logq):
        e = np.linalg.eigvals(hamiltonian(np.exp(2.0 * logq)))
        got = order(e[e.real < 0.0])
        if got.size != n:                          # poles on the imaginary axis: far from it
            return np.full(2 * n, 1e3)
        return np.concatenate([np.log(np.abs(got) / np.abs(want)),
                               got.imag / np.abs(got) - want.imag / np.abs(want)])

    # Several diagonal Q can place the same set (e.g. the slowest pole given to roll, pitch
    # or yaw): every converged start is kept and the one with the least gain |K| is taken.
    starts = [] if q0 is None else [np.log(np.sqrt(np.asarray(q0, dtype=float)))]
    starts += [np.full(n, v) for v in (0.0, -2.0, 2.0)]
    for i in range(n):
        s = np.zeros(n)
        s[i] = -2.0
        starts.append(s)
    found = []
    for s in starts:
        sol = least_squares(f, s, xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
        found.append(sol)
        if q0 is not None and s is starts[0] and sol.cost < 1e-16:
            break                   # a start given for continuity (the previous entry's Q)
    best_cost = min(sol.cost for sol in found)
    # every start that reached the least J (to rounding) is a solution; least |K| among them
    near = [sol.x for sol in found if sol.cost <= max(10.0 * best_cost, 1e-16)]
    best_x = min(near, key=lambda x: np.linalg.norm(lqr(lin, np.exp(2.0 * x), R).K))
    q = np.exp(2.0 * best_x)
    got = order(lqr(lin, q, R).poles.astype(complex))
    err = float(np.max(np.abs(got - want) / np.abs(want)))
    if err > POLE_TOL:
        raise ValueError(f"no diagonal Q places the poles {list(np.round(want, 4))}: the best "
                         f"places {list(np.round(got, 4))}")
    return q


def lqr_poles(lin: LinearModel, poles: Sequence[complex], R, q0=None) -> Design:
    """LQR with Q from pole assignment (eq. 4.23-4.31) and the given R (q0: a start, e.g.
    the previous reference's Q, so a schedule keeps one branch of the solutions)."""
    q = pole_assignment_q(lin, poles, R, q0)
    d = lqr(lin, q, R)
    want = np.sort_complex(np.asarray(poles, dtype=complex))
    err = float(np.max(np.abs(np.sort_complex(d.poles.astype(complex)) - want) / np.abs(want)))
    return d._replace(info={**d.info, "specified_poles": want, "pole_error": err})


# --------------------------------------------------------------------------- Elkrief / Bar-Shalom
def elkrief_lambda(A: np.ndarray, margin: float = ELKRIEF_MARGIN) -> float:
    """max(max_i sum_j |a_ij|, max_j sum_i |a_ij|) + margin (eq. 4.33, sec. 6.2.5)."""
    a = np.abs(np.asarray(A))
    return float(max(a.sum(axis=1).max(), a.sum(axis=0).max()) + margin)


def _elkrief_p(lin: LinearModel, lam: float) -> tuple[np.ndarray, float]:
    import control
    A, B = lin.A, lin.B
    Ahat = -(A + lam * np.eye(A.shape[0]))
    P = np.asarray(control.lyap(Ahat, B @ B.T))        # A^P + PA^' + BB' = 0 (eq. 4.35)
    return P, _rel(Ahat @ P + P @ Ahat.T + B @ B.T, B @ B.T, Ahat @ P)


def elkrief(lin: LinearModel, lam: float | None = None) -> Design:
    """Elkrief's law (eq. 4.33-4.36); ``lam`` defaults to the seed's rule."""
    bound = elkrief_lambda(lin.A, 0.0)
    lam = elkrief_lambda(lin.A) if lam is None else float(lam)
    if not lam > bound:
        raise ValueError(f"lambda* = {lam} must exceed max(mu_bar, mu_under) = {bound:.4f} (eq. 4.33)")
    P, res = _elkrief_p(lin, lam)
    K = lin.B.T @ np.linalg.inv(P)
    return Design(K, closed_loop_poles(lin.A, lin.B, K), "Lyapunov A^P + PA^' = -BB', A^ = -(A + lambda* I)",
                  res, P, {"lambda": lam, "mu_bound": bound})


def bar_shalom(lin: LinearModel, M: Sequence[float], lam: float | None = None) -> Design:
    """Bar-Shalom's law K = M B'P^-1 (eq. 4.37-4.38) on Elkrief's P."""
    m = np.asarray(M, dtype=float).reshape(-1)
    if m.size != lin.B.shape[1] or np.any(~(m > 0.0)) or np.any(m > 1.0):
        raise ValueError(f"M needs {lin.B.shape[1]} values in (0, 1], got {list(M)!r} (eq. 4.38)")
    d = elkrief(lin, lam)
    K = np.diag(m) @ d.K
    return Design(K, closed_loop_poles(lin.A, lin.B, K), d.solved, d.residual, d.P,
                  {**d.info, "M": m})


def battery_weights(pack_volts: Sequence[float], alpha: float = 3.0, full_v: float = 11.1,
                    empty_v: float = 9.9) -> np.ndarray:
    """m_i from each pack's measured voltage (eq. 6.44, m_i = tanh(alpha V_i)).

    As printed, tanh(3 V) is 1 for any 3S voltage; fig. 6.18 shows a curve that is 1 at the
    full voltage and falls towards 0 as the pack empties. The argument is therefore taken
    relative to the usable range, m_i = tanh(alpha (V_i - V_empty) / (V_full - V_empty)),
    normalised so a full pack gives 1 (and floored at 0.05: a law with m_i = 0 leaves that
    motor uncontrolled).
    """
    v = np.asarray(pack_volts, dtype=float)
    s = np.clip((v - empty_v) / (full_v - empty_v), 0.0, 1.0)
    return np.clip(np.tanh(alpha * s) / np.tanh(alpha), 0.05, 1.0)


# --------------------------------------------------------------------------- Gramians
def _van_loan(F: np.ndarray, W: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray]:
    """(int_0^t e^Fs W e^F's ds, e^Ft) with one expm (Van Loan 1978)."""
    from scipy.linalg import expm
    n = F.shape[0]
    C = np.block([[-F, W], [np.zeros((n, n)), F.T]])
    E = expm(C * t)
    eFt_T = E[n:, n:]                      # e^F't
    G = eFt_T.T @ E[:n, n:]
    return 0.5 * (G + G.T), eFt_T.T


def batz_kleinman(lin: LinearModel, tau: float) -> Design:
    """Batz-Kleinman (eq. 4.39-4.41): K = B'P(tau)^-1."""
    if not tau > 0.0:
        raise ValueError(f"tau must be > 0 (eq. 4.41), got {tau}")
    A, B = lin.A, lin.B
    BB = B @ B.T
    P, eAt = _van_loan(-A, BB, tau)        # e^-A tau
    K = B.T @ np.linalg.inv(P)
    # d/dt of the integrand gives A P + P A' = BB' - e^-A tau BB' e^-A' tau
    res = A @ P + P @ A.T - BB + eAt @ BB @ eAt.T
    return Design(K, closed_loop_poles(A, B, K), "P(tau) = int_0^tau e^-At BB' e^-A't dt",
                  _rel(res, BB, A @ P), P, {"tau": float(tau)})


def controllability_gramian(lin: LinearModel, T: float) -> tuple[np.ndarray, np.ndarray]:
    """(Pc(T) = int_0^T e^A(T-s) BB' e^A'(T-s) ds, e^AT) (eq. 4.44)."""
    return _van_loan(lin.A, lin.B @ lin.B.T, T)


def gramian(lin: LinearModel, T: float) -> Design:
    """The Gramian law in feedback form over a horizon T: K = B' e^A'T Pc(T)^-1 e^AT."""
    if not T > 0.0:
        raise ValueError(f"the horizon T must be > 0, got {T}")
    A, B = lin.A, lin.B
    Pc, eAT = controllability_gramian(lin, T)
    K = B.T @ eAT.T @ np.linalg.solve(Pc, eAT)
    # Pc solves A Pc + Pc A' + BB' = e^AT BB' e^A'T
    res = A @ Pc + Pc @ A.T + B @ B.T - eAT @ B @ B.T @ eAT.T
    return Design(K, closed_loop_poles(A, B, K), "Pc(T) = int_0^T e^A(T-s) BB' e^A'(T-s) ds",
                  _rel(res, B @ B.T, A @ Pc), Pc, {"T": float(T)})


class GramianTransfer(NamedTuple):
    """The open-loop law of eq. 4.43 from x0 at t0 to x1 at t0 + T (deviation coordinates)."""
    c: np.ndarray             # Pc(T)^-1 (e^AT x0 - x1)
    A: np.ndarray
    B: np.ndarray
    T: float

    def u(self, t: float) -> np.ndarray:
        """u~(t) for t in [0, T] after t0 (eq. 4.43)."""
        from scipy.linalg import expm
        return -self.B.T @ expm(self.A.T * (self.T - t)) @ self.c


def gramian_transfer(lin: LinearModel, x0, x1, T: float) -> GramianTransfer:
    Pc, eAT = controllability_gramian(lin, T)
    c = np.linalg.solve(Pc, eAT @ np.asarray(x0, dtype=float) - np.asarray(x1, dtype=float))
    return GramianTransfer(c, lin.A, lin.B, float(T))


# --------------------------------------------------------------------------- discrete
def discretize(lin: LinearModel, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of the zero-order-hold model at period dt (numpy only: the boot's
    stability check of a stored table runs it, and must not import scipy)."""
    return zoh(lin.A, lin.B, dt)


def dlqr(lin: LinearModel, dt: float, Q, R) -> Design:
    """``control.dlqr`` on the ZOH model at the loop period dt (the firmware's own loop)."""
    import control
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    n, m = lin.B.shape
    Q = np.asarray(Q, dtype=float)
    R = np.asarray(R, dtype=float)
    Q = _diag(Q, n, "Q") if Q.ndim == 1 else Q
    R = _diag(R, m, "R") if R.ndim == 1 else R
    Phi, Gam = discretize(lin, dt)
    K, P, _ = control.dlqr(Phi, Gam, Q, R)
    K, P = np.asarray(K), np.asarray(P)
    G = R + Gam.T @ P @ Gam
    res = Phi.T @ P @ Phi - P - Phi.T @ P @ Gam @ np.linalg.solve(G, Gam.T @ P @ Phi) + Q
    z = closed_loop_poles(Phi, Gam, K)
    s = np.log(z.astype(complex)) / dt
    return Design(K, s[np.lexsort((s.imag, s.real))],
                  "DARE Phi'P Phi - P - Phi'P Gam (R + Gam'P Gam)^-1 Gam'P Phi + Q = 0",
                  _rel(res, Q, P), P, {"dt": float(dt), "z_poles": z, "Q": np.diag(Q).copy(),
                                       "R": np.diag(R).copy()})
