"""The estimator's discrete-time design steps in numpy: the process-noise integral and the
steady Kalman covariance (the DARE). Every boot designs the estimator, so these run where
importing scipy and python-control (about 1 s) would dominate start-up; the tests hold them
against ``control.dlqe`` and a quadrature of the Van Loan integral.
"""
from __future__ import annotations

import numpy as np

from ..control.linearize import expm


def filter_dare(Phi, C, Qd, Rd, rtol: float = 1e-15, max_iter: int = 100) -> np.ndarray:
    """A-priori steady covariance P of the discrete Kalman filter, the solution of
    ``P = Phi P Phi' - Phi P C' (C P C' + R)^-1 C P Phi' + Qd`` (the DARE ``control.dlqe``
    solves), by the structure-preserving doubling algorithm (Chu, Fan, Lin 2005) on its
    dual ``X = A' X (I + G X)^-1 A + H`` with A = Phi', G = C' R^-1 C, H = Qd:

        W = I + G_k H_k,  A_k+1 = A_k W^-1 A_k,  G_k+1 = G_k + A_k W^-1 G_k A_k',
        H_k+1 = H_k + A_k' H_k W^-1 A_k,  H_k -> P.

    Quadratic convergence when the filter is strictly stable; with poles on the unit circle
    (a zero bias walk leaves a constant state) linear, halving the error each step."""
    A = np.array(Phi, dtype=float).T
    C = np.atleast_2d(np.asarray(C, dtype=float))
    G = C.T @ np.linalg.solve(np.atleast_2d(np.asarray(Rd, dtype=float)), C)
    H = np.array(Qd, dtype=float)
    ident = np.eye(A.shape[0])
    for _ in range(max_iter):
        W = ident + G @ H
        WA = np.linalg.solve(W, A)
        WG = np.linalg.solve(W, G)
        H_next = H + A.T @ H @ WA
        G = G + A @ WG @ A.T
        A = A @ WA
        H_next = 0.5 * (H_next + H_next.T)
        G = 0.5 * (G + G.T)
        done = np.abs(H_next - H).max() <= rtol * np.abs(H_next).max()
        H = H_next
        if done:
            return H
    raise ValueError(f"the Kalman DARE did not converge in {max_iter} doubling steps")


def van_loan_qd(A, G, Qc, ts_s: float) -> np.ndarray:
    """Qd = int_0^Ts e^{A t} G Qc G' e^{A' t} dt (Van Loan 1978), as MATLAB kalmd."""
    A = np.atleast_2d(A); G = np.atleast_2d(G)
    n = A.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -A
    big[:n, n:] = G @ np.atleast_2d(Qc) @ G.T
    big[n:, n:] = A.T
    e = expm(big * ts_s)
    phi = e[n:, n:].T
    qd = phi @ e[:n, n:]
    return 0.5 * (qd + qd.T)
