"""Every design solves its equation: the residual, recomputed here from the returned P
(not taken from the design's own report), is below 1e-9 relative at every reference.

CARE (eq. 4.4), Lyapunov (eq. 4.35), the Batz-Kleinman integral's differential identity
(eq. 4.41: A P + P A' = BB' - e^-A tau BB' e^-A' tau), the controllability Gramian's
(eq. 4.44: A Pc + Pc A' + BB' = e^AT BB' e^A'T) and the DARE of the 400 Hz design.
"""
import numpy as np
import pytest
from scipy.linalg import expm

from firmware_py.control.design import methods

from .conftest import PAIRS, REFS, rel

TOL = 1e-9


def recomputed_residual(method: str, lin, d) -> float:
    A, B, P = lin.A, lin.B, d.P
    n = A.shape[0]
    BB = B @ B.T
    if method == "lqr":
        Q, R = np.diag(d.info["Q"]), np.diag(d.info["R"])
        np.testing.assert_allclose(d.K, np.linalg.solve(R, B.T @ P), rtol=1e-9, atol=1e-12)
        quad = P @ B @ np.linalg.solve(R, B.T) @ P
        return rel(A.T @ P + P @ A - quad + Q, A.T @ P, quad, Q)
    if method in ("elkrief", "bar-shalom"):
        Ahat = -(A + d.info["lambda"] * np.eye(n))
        M = d.info.get("M", np.ones(4))
        np.testing.assert_allclose(d.K, np.diag(M) @ B.T @ np.linalg.inv(P), rtol=1e-9, atol=1e-12)
        return rel(Ahat @ P + P @ Ahat.T + BB, Ahat @ P, BB)
    if method == "batz-kleinman":
        E = expm(-A * d.info["tau"])
        np.testing.assert_allclose(d.K, B.T @ np.linalg.inv(P), rtol=1e-9, atol=1e-12)
        return rel(A @ P + P @ A.T - BB + E @ BB @ E.T, A @ P, BB, E @ BB @ E.T)
    if method == "gramian":
        E = expm(A * d.info["T"])
        return rel(A @ P + P @ A.T + BB - E @ BB @ E.T, A @ P, BB, E @ BB @ E.T)
    # dlqr, lqi: the DARE of the ZOH model at the loop period
    Phi, Gam = methods.discretize(lin, d.info["dt"])
    np.testing.assert_allclose(Phi, expm(A * d.info["dt"]), rtol=1e-12, atol=1e-15)
    Q, R = np.diag(d.info["Q"]), np.diag(d.info["R"])
    G = R + Gam.T @ P @ Gam
    np.testing.assert_allclose(d.K, np.linalg.solve(G, Gam.T @ P @ Phi), rtol=1e-9, atol=1e-12)
    quad = Phi.T @ P @ Gam @ np.linalg.solve(G, Gam.T @ P @ Phi)
    return rel(Phi.T @ P @ Phi - P - quad + Q, P, quad, Q)


@pytest.mark.parametrize("model, method", PAIRS)
def test_every_design_solves_its_equation_to_1e_9_at_every_reference(design, model, method):
    for te in design(model, method):
        r = recomputed_residual(method, te.lin, te.design)
        assert r < TOL, f"{model} {method} at {te.at}: residual {r:.2e}"
        assert te.design.residual < TOL                       # and the design says so too
    assert len(design(model, method)) == len(REFS)


@pytest.mark.parametrize("model, method", PAIRS)
def test_every_solution_matrix_is_symmetric_positive_definite(design, model, method):
    for te in design(model, method):
        P = te.design.P
        np.testing.assert_allclose(P, P.T, rtol=0, atol=1e-9 * np.abs(P).max())
        assert np.linalg.eigvalsh(0.5 * (P + P.T)).min() > 0.0
