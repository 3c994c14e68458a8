"""design_table: every (model, method) pair at the four seed references gives entries whose
closed loops are stable on the linear model, continuously and as the 400 Hz loop flies them;
bad combinations and names are refused."""
import dataclasses

import numpy as np
import pytest

from firmware_py.control.design import table
from firmware_py.control.design.entry import MODELS

from .conftest import LOOP_DT_S, PAIRS, REFS, SEED, lin_at

# Known exceptions to "stable at 400 Hz" (both continuous-stable):
#  * the seed's attitude LQR (poles at -1649 rad/s, eq. 6.32): documented, test_lqr.py;
#  * full12 LQR with design_table's defaults (R = 0.04 I of the 5 V Bryson rule, Q from the
#    tight physical Maxima): a -824 rad/s pole, |z| = 1.09 -- a table.py default, reported.
UNSTABLE_AT_400_HZ = {("attitude6", "lqr")}


@pytest.mark.parametrize("model, method", PAIRS)
def test_design_table_gives_one_entry_per_reference_with_the_models_shapes(design, model, method):
    entries = design(model, method)
    n = len(MODELS[model if method != "lqi" else "full12i"])
    assert [te.at for te in entries] == list(REFS)
    for te in entries:
        e = te.entry
        assert e.method == method and e.model == (model if method != "lqi" else "full12i")
        assert e.K.shape == (4, n) and e.x_eq.shape == (n,) and e.u_eq.shape == (4,)
        assert np.all(np.isfinite(e.K))
        np.testing.assert_array_equal(e.K, te.design.K)
        np.testing.assert_array_equal(e.x_eq, te.lin.x_eq)
        np.testing.assert_allclose(e.u_eq, SEED.hover_volts(), atol=1e-9)
        assert e.sched == ((0, 1) if model == "attitude6" else (0, 1, 2))   # roll, pitch / position


@pytest.mark.parametrize("model, method", PAIRS)
def test_every_closed_loop_is_stable_on_the_linear_model_at_every_reference(design, model, method):
    for te in design(model, method):
        A, B = te.lin.A, te.lin.B
        poles = np.linalg.eigvals(A - B @ te.entry.K)
        assert poles.real.max() < 0.0, (te.at, poles.real.max())
        # the design's own poles are those of A - BK (continuous) or their s equivalents
        if method not in ("dlqr", "lqi"):
            np.testing.assert_allclose(np.sort(te.design.poles.real), np.sort(poles.real),
                                       rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("model, method", [p for p in PAIRS if p not in UNSTABLE_AT_400_HZ])
def test_every_entry_is_stable_as_the_400_hz_loop_flies_it(design, model, method):
    for te in design(model, method):
        margin = table.stability_margin(te.entry, SEED, LOOP_DT_S)
        assert margin < 1.0, (te.at, margin)


def test_lqi_designs_the_16_state_integral_model(design):
    for te in design("full12", "lqi"):
        assert te.entry.model == "full12i" and te.entry.K.shape == (4, 16)
        assert te.lin.A.shape == (16, 16)
        # the integrators are fed back: no integral column of K is zero
        assert np.abs(te.entry.K[:, 12:]).max(axis=0).min() > 1e-3
    a = design("full12", "lqi")[0].entry.K
    np.testing.assert_allclose(design("full12i", "lqi")[0].entry.K, a)
    np.testing.assert_allclose(design("full12i", "dlqr")[0].entry.K, a)


def test_stability_margin_flags_a_gain_that_destabilises_the_sampled_loop(design):
    te = design("attitude6", "elkrief")[0]
    assert table.stability_margin(te.entry, SEED, LOOP_DT_S) < 1.0
    hot = dataclasses.replace(te.entry, K=te.entry.K * 400.0)
    assert table.stability_margin(hot, SEED, LOOP_DT_S) > 1.0


@pytest.mark.parametrize("model, method", [("full12i", "elkrief"), ("full12i", "bar-shalom"),
                                           ("full12i", "batz-kleinman"), ("full12i", "gramian"),
                                           ("full12i", "lqr")])
def test_design_table_refuses_integral_action_with_a_method_other_than_lqi(model, method):
    with pytest.raises(ValueError, match="full12i .* lqi/dlqr"):
        table.design_table(model, method, ["1"], SEED)


def test_design_table_refuses_lqi_on_the_attitude_model():
    with pytest.raises(ValueError):
        table.design_table("attitude6", "lqi", ["1"], SEED)


def test_design_table_refuses_unknown_names():
    with pytest.raises(ValueError, match="unknown method 'pid'"):
        table.design_table("full12", "pid", ["1"], SEED)
    with pytest.raises(ValueError, match="unknown model 'full13'"):
        table.design_table("full13", "elkrief", ["1"], SEED)
    with pytest.raises(ValueError, match="unknown reference '5' for attitude6"):
        table.design_table("attitude6", "elkrief", ["1", "5"], SEED)


def test_design_table_passes_its_options_to_the_method():
    lam = table.design_table("attitude6", "elkrief", ["2"], SEED, lam=5.0)[0].design
    assert lam.info["lambda"] == 5.0 and lam.poles.real.max() < -5.0
    tau = table.design_table("full12", "batz-kleinman", ["1"], SEED, tau=2.0)[0].design
    assert tau.info["tau"] == 2.0
    assert table.design_table("full12", "gramian", ["1"], SEED)[0].design.info["T"] == 0.8
    bk6 = table.design_table("attitude6", "batz-kleinman", ["1"], SEED)[0].design
    assert bk6.info["tau"] == 0.25
    m = table.design_table("attitude6", "bar-shalom", ["1"], SEED, m_diag=(1, 1, 1, 0.5))[0]
    np.testing.assert_array_equal(m.design.info["M"], [1, 1, 1, 0.5])
    hover = table.design_table("attitude6", "lqr", ["hover"], SEED, q_diag=np.ones(6))[0]
    assert hover.entry.sched == ()              # a single hover entry applies everywhere
    np.testing.assert_allclose(hover.design.info["Q"], 1.0)


def test_the_entries_x_eq_are_the_seeds_reference_states(design):
    for model, method in (("attitude6", "elkrief"), ("full12", "elkrief")):
        for te in design(model, method):
            np.testing.assert_array_equal(te.entry.x_eq, lin_at(model, te.at).x_eq)
