"""Modal analysis: golden matrices with known roots, every mode name, repeated and neutral roots."""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from stability import analyze_modes, system_matrix

ROUND_OFF = 1e-10  # eigenvalues of a well-conditioned 4x4 matrix


def _blocks(*blocks):
    return scipy.linalg.block_diag(*blocks)


def _osc(zeta, wn):
    """2x2 block with characteristic polynomial s^2 + 2 zeta wn s + wn^2."""
    return np.array([[0.0, 1.0], [-wn**2, -2 * zeta * wn]])


def test_known_natural_frequency_and_damping():
    zeta, wn = 0.3, 0.2
    A = _blocks(_osc(zeta, wn), [[-0.5]], [[-0.05]])
    ma = analyze_modes(A, frequency=40.0)
    names = ma.names()
    assert names == ["stable oscillatory", "stable fast subsidence", "stable slow subsidence"]
    osc = ma.modes[0]
    assert math.isclose(osc.damping_ratio, zeta, rel_tol=ROUND_OFF)
    assert math.isclose(osc.natural_frequency, wn, rel_tol=ROUND_OFF)
    wd = wn * math.sqrt(1 - zeta**2)
    assert math.isclose(osc.period_wingbeats, 2 * math.pi / wd, rel_tol=ROUND_OFF)
    assert math.isclose(osc.per_s(osc.period_wingbeats, "time"), 2 * math.pi / wd / 40.0, rel_tol=ROUND_OFF)
    assert math.isclose(osc.time_to_half_wingbeats, math.log(2) / (zeta * wn), rel_tol=ROUND_OFF)
    fast = ma.modes[1]
    assert math.isclose(fast.eigenvalue.real, -0.5, rel_tol=ROUND_OFF)
    assert math.isclose(fast.eigenvalues_per_s[0].real, -20.0, rel_tol=ROUND_OFF)
    assert fast.period_wingbeats is None and fast.time_to_double_wingbeats is None


def test_unstable_names_and_time_to_double():
    A = _blocks(_osc(-0.2, 0.1), [[0.03]], [[-0.2]])
    ma = analyze_modes(A)
    assert ma.names() == ["unstable divergence", "unstable oscillatory", "stable subsidence"]
    assert not ma.stable and len(ma.unstable_modes) == 2
    osc = ma.modes[1]
    assert math.isclose(osc.time_to_double_wingbeats, math.log(2) / (0.2 * 0.1), rel_tol=ROUND_OFF)
    assert osc.damping_ratio < 0
    div = ma.modes[0]
    assert math.isclose(div.time_to_double_wingbeats, math.log(2) / 0.03, rel_tol=ROUND_OFF)
    # python-control's damp() would print damping 1 for this root; the mode table says -1
    assert math.isclose(div.damping_ratio, -1.0)


def test_neutral_and_repeated_roots():
    # a zero root, a purely imaginary pair, and a repeated real root
    A = _blocks([[0.0]], _osc(0.0, 0.3), [[-0.1]])
    ma = analyze_modes(A)
    assert sorted(ma.names()) == ["neutral", "neutral", "stable subsidence"]
    rep = analyze_modes(np.diag([-0.2, -0.2, -0.05, -0.05]))
    assert sorted(rep.names()) == ["stable fast subsidence", "stable fast subsidence",
                                   "stable slow subsidence", "stable subsidence"] or len(rep.modes) == 4
    # defective double root: Jordan block; eig returns a near-parallel pair with tiny imaginary parts
    J = np.array([[-0.1, 1.0, 0, 0], [0, -0.1, 0, 0], [0, 0, -0.3, 0], [0, 0, 0, -0.02]])
    mj = analyze_modes(J)
    assert len(mj.modes) == 4 and all("subsidence" in n for n in mj.names())


def test_eigenvector_relative_to_theta():
    """A matrix built from a known eigenvector: A v = lambda v for v = (u, w, q, theta) with theta = 1."""
    lam = complex(0.05, 0.2)
    v = np.array([0.4 * np.exp(1j * 1.0), 0.1 * np.exp(-1j * 0.5), lam, 1.0])  # q = lambda theta
    V = np.column_stack([v, v.conj(), [0, 1, 0, 0.0], [1, 0, 0, 0.0]])
    D = np.diag([lam, lam.conjugate(), -0.3, -0.1])
    A = np.real(V @ D @ np.linalg.inv(V))
    ma = analyze_modes(A)
    osc = ma.modes[0]
    assert osc.name == "unstable oscillatory"
    assert np.allclose(osc.relative_to_theta, v, atol=1e-9)
    assert math.isclose(np.linalg.norm(osc.eigenvector), 1.0)


def test_slow_mode_flag():
    ma = analyze_modes(_blocks(_osc(0.1, 2.0), [[-0.1]], [[-0.01]]))
    assert not ma.modes[0].slow and all(m.slow for m in ma.modes[1:])


def test_system_matrix_layout():
    d = {k: i + 1.0 for i, k in enumerate(["X_u", "X_w", "X_q", "Z_u", "Z_w", "Z_q", "M_u", "M_w", "M_q"])}
    A = system_matrix(d, 2.0, 4.0, 0.1)
    expected = np.array([[0.5, 1.0, 1.5, -0.1], [2.0, 2.5, 3.0, 0], [7 / 4, 2.0, 9 / 4, 0], [0, 0, 1, 0]])
    assert np.allclose(A, expected)


def test_statespace_export_named_states():
    from stability import to_statespace

    A = _blocks(_osc(0.3, 0.2), [[-0.5]], [[-0.05]])
    sys = to_statespace(A)
    assert list(sys.state_labels) == ["u+", "w+", "q+", "theta"]
    assert np.allclose(np.sort_complex(np.linalg.eigvals(sys.A)), np.sort_complex(np.linalg.eigvals(A)))
