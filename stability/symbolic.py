"""Symbolic analysis of the nondimensional system matrix (004, eq. 3) with sympy.

The characteristic polynomial ``det(lam I - A)`` (``lam``: the eigenvalue, per wingbeat) in the
derivative symbols ``X_u ... M_q`` (the nondimensional derivatives ``X_u+ ...``) and ``m_plus``,
``Iy_plus``, ``g_plus`` (``m+``, ``I_y+``, ``g+``); the Routh-Hurwitz conditions of the quartic; and
the approximate literal factors of hover (a decoupled heave root and the cubic of the u-q-theta
motion), with their error against the exact roots.

Approximate factors. Expanding the determinant along the ``w`` row (or column) shows that
``lambda = Z_w+/m+`` is an exact root, and the remaining roots those of the u-q-theta cubic

    lambda^3 - (X_u+/m+ + M_q+/I_y+) lambda^2 + (X_u+ M_q+ - X_q+ M_u+)/(m+ I_y+) lambda
             + g+ M_u+/I_y+ = 0,

whenever the ``w`` row holds nothing but ``Z_w`` (``Z_u = Z_q = 0``) or the ``w`` column holds
nothing but ``Z_w`` (``X_w = M_w = 0``). The neglected terms are the products of the two, chiefly
``Z_u M_w`` and ``Z_u X_w``; the error reported below measures them. This is the factorisation used
in the hover analyses of Sun's group (e.g. Sun & Xiong 2005) and in helicopter hover theory (the
decoupled heave subsidence and the pitch-surge cubic whose constant term ``g+ M_u+/I_y+`` makes
``M_u > 0`` produce an unstable oscillation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import linear_sum_assignment

from derivatives.estimator import NAMES
from models.errors import AnalysisError

from .system import system_matrix

#: the symbolic coefficients must agree with numpy.poly of the numeric matrix to 1e-10,
#: absolute for coefficients below 1 in size and relative above (numpy.poly goes through the
#: eigenvalues, so it carries ~1e-15 round-off on the O(1e-3..1) coefficients of a hover matrix)
POLY_MATCH_TOLERANCE = 1e-10
#: name of the eigenvalue symbol in the printed polynomial: not ``lambda``, a Python keyword that
#: ``sympy.sympify`` cannot read back
LAMBDA = "lam"


@lru_cache(maxsize=1)
def _symbols():
    import sympy as sp

    der = {k: sp.Symbol(k, real=True) for k in NAMES}
    m, I, g = sp.symbols("m_plus Iy_plus g_plus", positive=True)
    lam = sp.Symbol(LAMBDA)
    return sp, der, m, I, g, lam


def symbol_names() -> dict:
    """Meaning of the symbols used in the expressions."""
    out = {k: f"{k}+ (nondimensional derivative, docs/axes-and-scales.md)" for k in NAMES}
    out.update({"m_plus": "m+", "Iy_plus": "Iy+", "g_plus": "g+", LAMBDA: "eigenvalue, per wingbeat"})
    return out


@lru_cache(maxsize=1)
def symbolic_system_matrix():
    """004, eq. 3 as a ``sympy.Matrix`` in the derivative symbols and ``m_plus, Iy_plus, g_plus``."""
    sp, d, m, I, g, _ = _symbols()
    return sp.Matrix([
        [d["X_u"] / m, d["X_w"] / m, d["X_q"] / m, -g],
        [d["Z_u"] / m, d["Z_w"] / m, d["Z_q"] / m, 0],
        [d["M_u"] / I, d["M_w"] / I, d["M_q"] / I, 0],
        [0, 0, 1, 0],
    ])


@lru_cache(maxsize=1)
def characteristic_coefficients() -> tuple:
    """Coefficients ``(1, a3, a2, a1, a0)`` of ``det(lambda I - A)``, highest power first (sympy)."""
    sp, *_, lam = _symbols()
    # Berkowitz's division-free algorithm: det(lambda I - A) without a symbolic determinant expansion
    coeffs = symbolic_system_matrix().charpoly(lam).all_coeffs()
    return tuple(sp.together(sp.expand(c)) for c in coeffs)


@lru_cache(maxsize=1)
def routh_hurwitz_conditions() -> tuple:
    """Routh-Hurwitz conditions of the monic quartic ``lambda^4 + a3 lambda^3 + a2 lambda^2 + a1 lambda + a0``.

    All roots have negative real parts if and only if every listed expression is positive:
    ``a3, a2, a1, a0`` and the Hurwitz determinants ``Delta2 = a3 a2 - a1`` and
    ``Delta3 = a3 a2 a1 - a1^2 - a3^2 a0`` (``a2 > 0`` and ``a1 > 0`` are implied by the others but are
    listed because they read directly in the derivatives).

    Returns
    -------
    tuple of (label, sympy expression)
    """
    sp, *_ = _symbols()
    _, a3, a2, a1, a0 = characteristic_coefficients()
    return (
        ("a3 > 0", a3),
        ("a2 > 0", a2),
        ("a1 > 0", a1),
        ("a0 > 0", a0),
        ("Delta2 = a3 a2 - a1 > 0", sp.together(sp.expand(a3 * a2 - a1))),
        ("Delta3 = a3 a2 a1 - a1^2 - a3^2 a0 > 0", sp.together(sp.expand(a3 * a2 * a1 - a1**2 - a3**2 * a0))),
    )


@lru_cache(maxsize=1)
def hover_factors():
    """The approximate literal factors of hover: the heave root and the u-q-theta cubic.

    Returns
    -------
    heave : sympy expression
        ``Z_w / m_plus``.
    cubic : tuple of sympy expressions
        Coefficients of the monic cubic ``det(lambda I - A_{u,q,theta})``, highest power first.
    """
    sp, d, m, I, g, lam = _symbols()
    A = symbolic_system_matrix()
    cubic = A.extract([0, 2, 3], [0, 2, 3]).charpoly(lam).all_coeffs()
    return d["Z_w"] / m, tuple(sp.together(sp.expand(c)) for c in cubic)


@lru_cache(maxsize=1)
def _printed() -> tuple:
    """Printed forms (they do not depend on the flyer): polynomial, its LaTeX, coefficients, RH, cubic."""
    sp, *_ = _symbols()
    coeffs = characteristic_coefficients()
    # highest power first (sympy's printer orders the terms its own way)
    powers = (f"{LAMBDA}**3", f"{LAMBDA}**2", LAMBDA, "")
    tex_powers = (r"\lambda^{3}", r"\lambda^{2}", r"\lambda", "")
    poly_str = " + ".join([f"{LAMBDA}**4"] + [f"({c})*{p}" if p else f"({c})" for c, p in zip(coeffs[1:], powers)])
    poly_tex = " + ".join([r"\lambda^{4}"] + [rf"\left({sp.latex(c)}\right){p}" for c, p in zip(coeffs[1:], tex_powers)])
    return (poly_str, poly_tex, tuple(str(c) for c in coeffs), tuple(str(e) for _, e in routh_hurwitz_conditions()),
            tuple(str(c) for c in hover_factors()[1]))


def _values(derivatives: dict, m_plus: float, Iy_plus: float, g_plus: float) -> tuple:
    return tuple(float(derivatives[k]) for k in NAMES) + (float(m_plus), float(Iy_plus), float(g_plus))


def _evaluate(expr, values: tuple) -> float:
    """``expr`` at ``values`` (the order of :func:`_values`), compiled once per expression.

    Raises
    ------
    AnalysisError
        When the value is beyond double precision (the coefficients are products of up to five
        derivatives and parameters: finite inputs of 1e60 and more can overflow).
    """
    try:
        v = float(_compiled(expr)(*values))
    except (OverflowError, ZeroDivisionError):
        v = float("nan")
    if not math.isfinite(v):
        raise AnalysisError("a coefficient of the characteristic polynomial is beyond double precision for these "
                            "derivatives and m+, Iy+, g+: check their values")
    return v


@lru_cache(maxsize=64)
def _compiled(expr):
    sp, d, m, I, g, _ = _symbols()
    return sp.lambdify([d[k] for k in NAMES] + [m, I, g], expr, modules="math")


@dataclass(frozen=True)
class SymbolicAnalysis:
    """The symbolic characteristic polynomial, evaluated and checked against the numeric matrix.

    Attributes
    ----------
    polynomial, latex : str
        ``det(lam I - A)``, highest power first, as a string ``sympy.sympify`` reads back (symbol ``lam``,
        the eigenvalue per wingbeat) and as LaTeX (``\\lambda``).
    coefficients : tuple of str
        ``1, a3, a2, a1, a0`` as expressions (sympy ``str``), highest power first.
    coefficient_values : ndarray (5,)
        The same evaluated for the flyer.
    numeric_coefficients : ndarray (5,)
        ``numpy.poly`` of the numeric system matrix (independent route, through its eigenvalues).
    max_coefficient_error : float
        Largest ``|symbolic - numeric| / max(1, |numeric|)``.
    matches_numeric : bool
        ``max_coefficient_error <= POLY_MATCH_TOLERANCE``.
    routh_hurwitz : tuple of dict
        ``{"condition", "expression", "value", "satisfied"}`` each.
    routh_hurwitz_stable : bool
        All conditions satisfied (all roots in the left half plane).
    heave_root : dict
        ``{"expression", "value"}`` of the approximate heave root.
    cubic : dict
        ``{"coefficients": [str], "values": [float]}`` of the approximate u-q-theta cubic.
    approximate_roots : list of dict
        Each approximate root with the exact root it approximates (assignment by distance), the
        absolute and relative error.
    coupling : dict
        The products neglected by the factorisation.
    max_relative_root_error : float
        Largest ``|approximate - exact| / |exact|`` of the four roots.
    """

    polynomial: str
    latex: str
    coefficients: tuple
    coefficient_values: np.ndarray
    numeric_coefficients: np.ndarray
    max_coefficient_error: float
    matches_numeric: bool
    routh_hurwitz: tuple
    routh_hurwitz_stable: bool
    heave_root: dict
    cubic: dict
    approximate_roots: list
    coupling: dict
    max_relative_root_error: float


def symbolic_analysis(derivatives: dict, m_plus: float, Iy_plus: float, g_plus: float) -> SymbolicAnalysis:
    """Characteristic polynomial, Routh-Hurwitz conditions and hover factors, evaluated for one flyer.

    Parameters
    ----------
    derivatives : dict
        Nondimensional ``X_u ... M_q``.
    m_plus, Iy_plus, g_plus : float
        ``m+``, ``I_y+``, ``g+``.
    """
    vals = _values(derivatives, m_plus, Iy_plus, g_plus)
    coeffs = characteristic_coefficients()
    cvals = np.array([_evaluate(c, vals) for c in coeffs])
    A = system_matrix(derivatives, m_plus, Iy_plus, g_plus)
    numeric = np.real(np.poly(A))
    err = float(np.max(np.abs(cvals - numeric) / np.maximum(1.0, np.abs(numeric))))
    poly_str, poly_tex, coeff_strs, rh_strs, cubic_strs = _printed()

    rh = []
    for (label, expr), text in zip(routh_hurwitz_conditions(), rh_strs):
        v = _evaluate(expr, vals)
        rh.append({"condition": label, "expression": text, "value": v, "satisfied": bool(v > 0)})

    heave, cubic = hover_factors()
    h_val = _evaluate(heave, vals)
    c_vals = [_evaluate(c, vals) for c in cubic]
    approx = np.concatenate([[complex(h_val)], np.roots(c_vals).astype(complex)])
    exact = np.linalg.eigvals(A)
    rows, cols = linear_sum_assignment(np.abs(approx[:, None] - exact[None, :]))
    roots = []
    rel_max = 0.0
    for i, j in zip(rows, cols):
        a, e = complex(approx[i]), complex(exact[j])
        rel = abs(a - e) / max(abs(e), 1e-300)
        rel_max = max(rel_max, rel)
        roots.append({"factor": "heave" if i == 0 else "cubic", "approximate": a, "exact": e,
                      "error": abs(a - e), "relative_error": rel})
    dv = {k: float(derivatives[k]) for k in NAMES}
    coupling = {
        "note": "the factorisation is exact when Z_u = Z_q = 0 or X_w = M_w = 0; these products are what it neglects",
        "Z_u*M_w": dv["Z_u"] * dv["M_w"], "Z_u*X_w": dv["Z_u"] * dv["X_w"],
        "Z_q*M_w": dv["Z_q"] * dv["M_w"], "Z_q*X_w": dv["Z_q"] * dv["X_w"],
    }
    return SymbolicAnalysis(
        polynomial=poly_str, latex=poly_tex,
        coefficients=coeff_strs, coefficient_values=cvals, numeric_coefficients=numeric,
        max_coefficient_error=err, matches_numeric=bool(err <= POLY_MATCH_TOLERANCE),
        routh_hurwitz=tuple(rh), routh_hurwitz_stable=all(r["satisfied"] for r in rh),
        heave_root={"expression": str(heave), "value": h_val},
        cubic={"coefficients": list(cubic_strs), "values": c_vals},
        approximate_roots=roots, coupling=coupling, max_relative_root_error=float(rel_max),
    )
