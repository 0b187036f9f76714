"""The symbolic characteristic polynomial (stability.symbolic) against numpy and against hand algebra."""

from __future__ import annotations

import numpy as np
import pytest

sp = pytest.importorskip("sympy")

from derivatives.estimator import NAMES  # noqa: E402
from stability.symbolic import (POLY_MATCH_TOLERANCE, characteristic_coefficients, hover_factors,  # noqa: E402
                                routh_hurwitz_conditions, symbolic_analysis, symbolic_system_matrix)
from stability.system import system_matrix  # noqa: E402

M, I, G = 10.98, 4.18, 0.1315  # 004, section 2.1
#: hover-factor roots when the factorisation is exact: only round-off of numpy.roots/eigvals (~1e-15)
EXACT_FACTOR_TOLERANCE = 1e-12
#: Routh-Hurwitz is only compared with the eigenvalues away from the stability boundary, where
#: round-off (1e-15) cannot flip either verdict
BOUNDARY_MARGIN = 1e-6


def _S(name):
    return sp.Symbol(name, real=True)


def _random_derivs(rng):
    return dict(zip(NAMES, rng.uniform(-2.0, 2.0, 9)))


@pytest.mark.parametrize("seed", range(10))
def test_polynomial_matches_numpy_poly(seed):
    """numpy.poly goes through the eigenvalues of the numeric matrix: an independent route."""
    rng = np.random.default_rng(seed)
    d = _random_derivs(rng)
    m, Iy, g = rng.uniform(2, 20), rng.uniform(1, 10), rng.uniform(0.05, 0.5)
    sa = symbolic_analysis(d, m, Iy, g)
    assert sa.matches_numeric and sa.max_coefficient_error <= POLY_MATCH_TOLERANCE
    assert np.allclose(sa.coefficient_values, np.poly(system_matrix(d, m, Iy, g)), rtol=0, atol=1e-12)


def test_coefficients_against_hand_algebra():
    """a3 = -trace(A); a0 = det(A), expanded by hand along the theta column of 004 eq. 3:
    det A = g+ (M_w Z_u - M_u Z_w)/(m+^2 Iy+) * m+ ... = g+ (M_w Z_u - M_u Z_w)/(m+ Iy+)."""
    one, a3, a2, a1, a0 = characteristic_coefficients()
    m, Iy, g = sp.symbols("m_plus Iy_plus g_plus", positive=True)
    assert one == 1
    assert sp.simplify(a3 + (_S("X_u") / m + _S("Z_w") / m + _S("M_q") / Iy)) == 0
    assert sp.simplify(a0 - g * (_S("M_w") * _S("Z_u") - _S("M_u") * _S("Z_w")) / (m * Iy)) == 0
    # the same from sympy's determinant and trace of the matrix itself
    A = symbolic_system_matrix()
    assert sp.simplify(a0 - A.det()) == 0 and sp.simplify(a3 + A.trace()) == 0


def test_polynomial_vanishes_at_the_eigenvalues():
    rng = np.random.default_rng(42)
    d = _random_derivs(rng)
    sa = symbolic_analysis(d, M, I, G)
    for lam in np.linalg.eigvals(system_matrix(d, M, I, G)):
        assert abs(np.polyval(sa.coefficient_values, lam)) < 1e-12 * max(1.0, abs(lam) ** 4)


def test_routh_hurwitz_agrees_with_the_eigenvalues():
    rng = np.random.default_rng(7)
    verdicts = set()
    for _ in range(60):
        d = _random_derivs(rng)
        growth = np.max(np.linalg.eigvals(system_matrix(d, M, I, G)).real)
        if abs(growth) < BOUNDARY_MARGIN:
            continue
        sa = symbolic_analysis(d, M, I, G)
        assert sa.routh_hurwitz_stable == (growth < 0)
        verdicts.add(sa.routh_hurwitz_stable)
    assert verdicts == {True, False}  # both outcomes were exercised


def test_routh_hurwitz_conditions_are_expressions_in_the_derivatives():
    conds = routh_hurwitz_conditions()
    assert len(conds) == 6
    free = set().union(*(e.free_symbols for _, e in conds))
    assert {s.name for s in free} == set(NAMES) | {"m_plus", "Iy_plus", "g_plus"}


@pytest.mark.parametrize("r, stable, values", [
    # (lambda + 4)(lambda^3 + 3 lambda^2 + 2 lambda + r), expanded by hand:
    # r = 1: lambda^4 + 7 lambda^3 + 14 lambda^2 + 9 lambda + 4; Delta2 = 98 - 9 = 89,
    #        Delta3 = 7*14*9 - 9^2 - 7^2*4 = 605
    (1.0, True, (7.0, 14.0, 9.0, 4.0, 89.0, 605.0)),
    # r = 7 (> 3*2, the cubic's own Hurwitz limit): ... + 15 lambda + 28; Delta2 = 83,
    #        Delta3 = 1470 - 225 - 1372 = -127
    (7.0, False, (7.0, 14.0, 15.0, 28.0, 83.0, -127.0)),
])
def test_routh_hurwitz_values_of_a_known_quartic(r, stable, values):
    """The decoupled hover matrix with X_u/m+ = -1, M_q/Iy+ = -2, Z_w/m+ = -4 and g+ M_u/Iy+ = r: the
    pitch-surge cubic is lambda^3 + 3 lambda^2 + 2 lambda + r (stability.symbolic docstring)."""
    d = {k: 0.0 for k in NAMES}
    d.update(X_u=-1.0 * M, M_q=-2.0 * I, Z_w=-4.0 * M, M_u=r * I / G)
    sa = symbolic_analysis(d, M, I, G)
    got = [c["value"] for c in sa.routh_hurwitz]
    assert got == pytest.approx(values, rel=1e-12)
    assert sa.routh_hurwitz_stable is stable


def test_hover_factors_exact_when_the_heave_row_or_column_is_decoupled():
    rng = np.random.default_rng(3)
    for zero in (("Z_u", "Z_q"), ("X_w", "M_w")):
        d = _random_derivs(rng)
        d.update({k: 0.0 for k in zero})
        sa = symbolic_analysis(d, M, I, G)
        assert sa.max_relative_root_error < EXACT_FACTOR_TOLERANCE, zero
        heave = next(r for r in sa.approximate_roots if r["factor"] == "heave")
        assert heave["approximate"] == pytest.approx(d["Z_w"] / M)


def test_hover_factor_error_is_first_order_in_the_coupling():
    """The factorisation neglects the products Z_u M_w, Z_u X_w, ... : scaling Z_u alone by eps (Z_q = 0)
    scales the root error by eps to first order (halving eps halves the error within 10%)."""
    base = {k: 0.0 for k in NAMES}
    base.update(X_u=-0.9, X_w=-0.2, X_q=-0.1, Z_w=-2.3, M_u=0.9, M_w=1.5, M_q=-0.4)
    errs = []
    for eps in (1e-3, 5e-4):
        errs.append(max(r["error"] for r in symbolic_analysis(dict(base, Z_u=eps), M, I, G).approximate_roots))
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.1)


def test_hover_cubic_expression():
    heave, cubic = hover_factors()
    m, Iy, g = sp.symbols("m_plus Iy_plus g_plus", positive=True)
    assert sp.simplify(heave - _S("Z_w") / m) == 0
    # hand expansion of det(lambda I - A_uqtheta) (docstring of stability.symbolic)
    expected = (1, -(_S("X_u") / m + _S("M_q") / Iy), (_S("X_u") * _S("M_q") - _S("X_q") * _S("M_u")) / (m * Iy),
                g * _S("M_u") / Iy)
    assert all(sp.simplify(c - e) == 0 for c, e in zip(cubic, expected))


def test_printed_polynomial_reads_back_with_sympify():
    """The printed polynomial must parse with sympy.sympify (a symbol named after a Python keyword does
    not) and be the characteristic polynomial: its roots are the eigenvalues of the numeric matrix."""
    from stability.symbolic import LAMBDA

    rng = np.random.default_rng(7)
    d = _random_derivs(rng)
    sa = symbolic_analysis(d, M, I, G)
    expr = sp.sympify(sa.polynomial)
    names = {s.name for s in expr.free_symbols}
    assert names == set(NAMES) | {"m_plus", "Iy_plus", "g_plus", LAMBDA}
    subs = {sp.Symbol(k): v for k, v in d.items()} | {sp.Symbol("m_plus"): M, sp.Symbol("Iy_plus"): I,
                                                      sp.Symbol("g_plus"): G}
    lam = sp.Symbol(LAMBDA)
    poly = sp.Poly(expr.subs(subs), lam)
    # the numeric polynomial's coefficients against numpy.poly of the matrix (an independent route
    # through the eigenvalues; round-off ~1e-15 on O(1) coefficients)
    assert np.allclose([float(c) for c in poly.all_coeffs()], np.poly(system_matrix(d, M, I, G)), rtol=0, atol=1e-12)
