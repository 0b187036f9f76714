"""Property tests: nondimensional and dimensional eigenvalues agree after scaling (lambda = lambda+ n),
and the modes do not depend on the units or the order of the states."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from derivatives import ReferenceScales
from stability import analyze_modes, dimensional_system_matrix, system_matrix

def _same_roots(la, lb, tol):
    """Match the roots one to one, nearest first (sorting is fragile for roots with ~0 real parts)."""
    left = list(lb)
    for lam in la:
        j = int(np.argmin([abs(lam - x) for x in left]))
        if abs(lam - left.pop(j)) > tol:
            return False
    return True


NAMES = ["X_u", "X_w", "X_q", "Z_u", "Z_w", "Z_q", "M_u", "M_w", "M_q"]
derivs = st.fixed_dictionaries({k: st.floats(-3, 3, allow_nan=False) for k in NAMES})
pos = lambda lo, hi: st.floats(lo, hi, allow_nan=False)  # noqa: E731


@settings(max_examples=60, deadline=None)
@given(d=derivs, U=pos(0.5, 10), c=pos(1e-3, 3e-2), n=pos(10, 300), S=pos(1e-5, 3e-3), m=pos(1e-5, 3e-3),
       I=pos(1e-10, 1e-6))
def test_dimensional_and_nondimensional_eigenvalues_agree(d, U, c, n, S, m, I):
    s = ReferenceScales(U, c, 1 / n, S, 1.225, m, I, 9.81)
    dim = {k: v * s.derivative_scale(k[0], k[2]) for k, v in d.items()}
    A = system_matrix(d, s.m_plus, s.Iy_plus, s.g_plus)
    Ad = dimensional_system_matrix(dim, m, I, 9.81)
    # A is Ad in scaled variables: A = T Ad T^-1 t_w with T = diag(1/U, 1/U, t_w, 1)
    T = np.diag([1 / U, 1 / U, 1 / n, 1.0])
    assert np.allclose(A, T @ Ad @ np.linalg.inv(T) / n, rtol=1e-9, atol=1e-12 * np.abs(A).max())
    lam = np.linalg.eigvals(A) * n
    lam_d = np.linalg.eigvals(Ad)
    # defective roots move by ~eps^(1/k) under round-off (see below)
    assert _same_roots(lam, lam_d, 1e-4 * max(np.abs(lam_d).max(), 1e-300))


@settings(max_examples=60, deadline=None)
@given(d=derivs, mp=pos(1, 100), ip=pos(0.5, 50), gp=pos(0.005, 0.3), unit=pos(1e-3, 1e3),
       perm=st.permutations([0, 1, 2, 3]))
def test_modes_independent_of_units_and_state_order(d, mp, ip, gp, unit, perm):
    A = system_matrix(d, mp, ip, gp)
    ma = analyze_modes(A)
    # a change of velocity and angle units is a diagonal similarity: same eigenvalues, same names
    T = np.diag([unit, unit, 1 / unit, 2.0])
    mb = analyze_modes(T @ A @ np.linalg.inv(T))
    P = np.eye(4)[list(perm)]
    mc = analyze_modes(P @ A @ P.T)
    la = ma.eigenvalues
    # a defective root of multiplicity k moves by ~eps^(1/k) |lambda| under round-off: 1e-4 covers k <= 3
    tol = 1e-4 * max(1.0, np.abs(la).max())
    for other in (mb, mc):
        # a similarity keeps the characteristic polynomial; match the roots one to one (nearest first)
        assert np.allclose(np.poly(ma.A), np.poly(other.A), rtol=1e-9, atol=1e-12)
        assert _same_roots(la, other.eigenvalues, tol)
    assert sorted(ma.names()) == sorted(mc.names()) or np.min(np.abs(np.diff(np.abs(la)))) < 1e-6
