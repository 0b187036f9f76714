"""Control derivatives, controllability and LQR (stability.control_design) on known systems."""

from __future__ import annotations

import math

import numpy as np
import pytest

from derivatives.estimator import NAMES
from derivatives.scales import ReferenceScales
from models.errors import AnalysisError
from stability.control_design import (CONTROL_INPUTS, control_analysis, controllability, input_matrix,
                                      lqr_design, structured_feedback)
from stability.system import system_matrix

#: the double-integrator Riccati solution is closed-form; python-control's solver (scipy/slycot) is
#: accurate to round-off, 1e-10 leaves five decades
RICCATI_TOLERANCE = 1e-10
SQ3 = math.sqrt(3.0)


def test_lqr_of_the_double_integrator():
    """x'' = u, Q = I, R = 1: the Riccati equation A'S + SA - S B B' S + Q = 0 gives by hand
    S = [[sqrt 3, 1], [1, sqrt 3]], K = B'S = [1, sqrt 3] and closed-loop poles s^2 + sqrt3 s + 1 = 0,
    s = (-sqrt 3 +- i)/2 (damping ratio sqrt(3)/2)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    d = lqr_design(A, B, [1.0, 1.0], [1.0])
    assert np.allclose(d.S, [[SQ3, 1.0], [1.0, SQ3]], atol=RICCATI_TOLERANCE)
    assert np.allclose(d.K, [[1.0, SQ3]], atol=RICCATI_TOLERANCE)
    assert np.allclose(np.sort_complex(d.eigenvalues), np.sort_complex([(-SQ3 - 1j) / 2, (-SQ3 + 1j) / 2]),
                       atol=RICCATI_TOLERANCE)
    assert d.stable and d.q_weights == (1.0, 1.0) and d.r_weights == (1.0,)


def test_lqr_weights_scale_as_expected():
    """Double integrator with R = r: K = [1/sqrt r, sqrt(2/sqrt r)] (hand solution, same algebra)."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    for r in (0.25, 4.0):
        d = lqr_design(A, B, [1.0, 0.0], r)
        assert np.allclose(d.K, [[1 / math.sqrt(r), math.sqrt(2 / math.sqrt(r))]], atol=RICCATI_TOLERANCE)


def test_lqr_rejects_bad_weights():
    A, B = np.eye(2), np.ones((2, 1))
    with pytest.raises(ValueError, match="Q weights"):
        lqr_design(A, B, [1.0, -1.0])
    with pytest.raises(ValueError, match="R weights"):
        lqr_design(A, B, None, [1.0, 2.0])
    with pytest.raises(AnalysisError):
        lqr_design(np.eye(2), np.array([[1.0], [0.0]]))  # unstable mode 2 not stabilisable


def test_controllability():
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    assert controllability(A, np.array([[0.0], [1.0]]))["controllable"]
    c = controllability(A, np.array([[1.0], [0.0]]))  # force on the position only: velocity unreachable
    assert c["rank"] == 1 and not c["controllable"]


def test_input_matrix_matches_the_dimensional_state_equation():
    """B from nondimensional derivatives (004 eq. 3 rows) equals the dimensional B = [X_d/m, Z_d/m,
    M_d/Iy, 0] carried to nondimensional time and velocity: du+/dt+ = (t_w/U) du/dt, dq+/dt+ = t_w^2 dq/dt."""
    s = ReferenceScales(U_ref=2.07, c_ref=0.01, t_ref=1 / 36, S_ref=2.2e-3, air_density=1.25, mass=8.7e-4,
                        pitch_inertia=1.9e-7, gravity=9.81)
    D = np.array([[1.3e-3, -4.5e-4], [-1.7e-2, -7.7e-4], [-4.6e-7, 1.6e-4]])  # N, N m per rad
    nd = np.vstack([D[0] / s.force, D[1] / s.force, D[2] / s.moment])
    B = input_matrix(nd, s.m_plus, s.Iy_plus)
    B_dim = np.vstack([D[0] / s.mass, D[1] / s.mass, D[2] / s.pitch_inertia])
    expected = np.vstack([B_dim[0] * s.t_ref / s.U_ref, B_dim[1] * s.t_ref / s.U_ref, B_dim[2] * s.t_ref**2,
                          np.zeros(2)])
    assert np.allclose(B, expected, rtol=1e-12, atol=0)


def test_structured_feedback_on_a_decoupled_heave():
    """Heave decoupled (Z_u = Z_q = 0) and a pure-moment input: w is neither reached nor fed back in
    the LQR (its gain is exactly zero), so the u, q, theta feedback is the full LQR and stabilises the
    unstable oscillation of the M_u hover cubic."""
    d = {k: 0.0 for k in NAMES}
    d.update(X_u=-0.9, Z_w=-2.3, M_u=0.9, M_q=-0.4)
    A = system_matrix(d, 10.98, 4.18, 0.1315)
    b = np.array([0.0, 0.0, 0.6, 0.0])
    sf = structured_feedback(A, b, "mean_stroke_angle", ("u", "q", "theta"))
    assert abs(sf.full_state.K[0, 1]) < 1e-12
    assert np.allclose(sf.closed_loop, sf.full_state.closed_loop)
    assert sf.stable and sf.stabilizes_oscillatory
    assert set(sf.gains) == {"u", "q", "theta"}
    # open loop is unstable oscillatory
    assert np.max(np.linalg.eigvals(A).real) > 0


@pytest.fixture(scope="module")
def dragonfly_control():
    from stability.analysis import analyze

    r = analyze("dragonfly")
    return r, control_analysis(r)


def test_dragonfly_controllable_and_lqr_stable(dragonfly_control):
    """Sun & Wang 2007 (J. exp. Biol. 210:2714, Summary): 'although unstable, the flight is controllable',
    and the unstable oscillatory mode is stabilised by feeding back pitch attitude, pitch rate and
    horizontal velocity to the mean stroke angle."""
    r, ca = dragonfly_control
    assert not r.modal.stable
    assert ca.controllable and ca.controllability["rank"] == 4
    assert ca.closed_loop_stable and np.all(ca.closed_loop_modal.eigenvalues.real < 0)
    assert ca.pitch_feedback is not None and ca.pitch_feedback.stabilizes_oscillatory


def test_dragonfly_lqr_satisfies_the_riccati_equation(dragonfly_control):
    """Independent check of python-control's solution: A'S + SA - S B R^-1 B' S + Q = 0, K = R^-1 B' S."""
    _, ca = dragonfly_control
    A, B, S = ca.A, ca.derivatives.B, ca.lqr.S
    Q, R = np.diag(ca.lqr.q_weights), np.diag(ca.lqr.r_weights)
    res = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T) @ S + Q
    assert np.max(np.abs(res)) < 1e-9 * max(1.0, np.max(np.abs(S)))
    assert np.allclose(ca.lqr.K, np.linalg.solve(R, B.T @ S), atol=1e-10)


def test_dragonfly_B_agrees_with_the_trim_control_derivatives(dragonfly_control):
    """The trim's control effectiveness goes through the estimator's own nondimensionalisation
    (Derivatives.controls); the shared controls must give the same B columns."""
    r, ca = dragonfly_control
    cd = ca.derivatives
    assert cd.controls == CONTROL_INPUTS
    for c in ("mean_stroke_angle", "aoa_mean", "aoa_difference"):
        j = cd.controls.index(c)
        ref = r.derivatives.controls[c]
        assert cd.nondimensional[:, j] == pytest.approx([ref["X"], ref["Z"], ref["M"]], rel=1e-9, abs=1e-12)
        assert cd.B[:, j] == pytest.approx([ref["X"] / r.reference.m_plus, ref["Z"] / r.reference.m_plus,
                                            ref["M"] / r.reference.Iy_plus, 0.0], rel=1e-9, abs=1e-12)


def test_control_needs_a_flyer():
    from stability.tables import DerivativeTable, PlusReference
    from stability.analysis import analyze_table
    from derivatives.estimator import Derivatives

    t = DerivativeTable("t", "s", PlusReference(10.0, 4.0, 0.13), Derivatives({k: -0.1 for k in NAMES}))
    with pytest.raises(AnalysisError, match="derivative table"):
        control_analysis(analyze_table(t))


def test_statespace_of_a_bare_matrix_has_no_dummy_input():
    """Without B there is nothing to drive: no inputs at all (a zero input column would make every
    step response silently zero)."""
    from stability.system import to_statespace

    A = np.diag([-0.5, -0.2, -0.1, -0.05])
    sys = to_statespace(A)
    assert sys.ninputs == 0 and list(sys.state_labels) == ["u+", "w+", "q+", "theta"]


def test_statespace_of_an_analysis_takes_b_from_the_control_derivatives(bee):
    """The inputs are the trimmed flyer's controls, labelled; a step in stroke amplitude must raise the
    lift: Z is positive down, so w+ first falls (w+' = Z_Phi+/m+ < 0 at t = 0+, the physics of a larger
    stroke), and the response is not identically zero."""
    import control

    from stability import analyze
    from stability.system import to_statespace

    r = analyze(bee)
    sys = to_statespace(r)
    assert list(sys.input_labels) == list(CONTROL_INPUTS)
    j = list(CONTROL_INPUTS).index("stroke_amplitude")
    t = np.linspace(0.0, 0.5, 51)  # wingbeats: short against the slowest mode (tens of wingbeats)
    resp = control.forced_response(sys, t, np.vstack([np.ones_like(t) if k == j else np.zeros_like(t)
                                                      for k in range(sys.ninputs)]))
    w = np.asarray(resp.states)[1]
    assert w[-1] < 0 and np.max(np.abs(w)) > 0
    # the dimensional system's B is the SI control derivatives over m and I_y
    sd = to_statespace(r, dimensional=True)
    assert sd.ninputs == len(CONTROL_INPUTS) and np.all(np.isfinite(sd.B))


def test_statespace_of_a_derivative_table_needs_b(write_model, table_text):
    from stability import analyze
    from stability.system import to_statespace

    r = analyze(write_model(table_text, "table.toml"))
    with pytest.raises(AnalysisError, match="pass the input matrix B"):
        to_statespace(r)
    assert to_statespace(r.A, np.eye(4)[:, :1], inputs=["delta"]).input_labels == ["delta"]
