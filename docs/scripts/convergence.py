"""Convergence of the quasi-steady backend's derivatives and eigenvalues with its resolution.

Generates the section between ``<!-- generated: convergence -->`` and ``<!-- end generated:
convergence -->`` of docs/physics.md: every built-in model is trimmed and differentiated at the two
earlier defaults (whole-span Gauss rule) and at the present default grid (n_time x n_span, breakpoint
span rule), each grid with its own trim, and compared with a reference four times finer in both than the
default (breakpoint rule). ``python docs/scripts/convergence.py`` prints the markdown.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from derivatives import NAMES, ReferenceScales, estimate_derivatives, trim  # noqa: E402
from models import builtin_models, load_model  # noqa: E402
from models.backends.quasi_steady import DEFAULT_N_SPAN, DEFAULT_N_TIME, QuasiSteadyBackend  # noqa: E402
from stability.system import system_matrix  # noqa: E402

#: the earlier defaults (n_time, n_span, span rule): before the first convergence study, and the grid
#: that study chose for the whole-span Gauss rule
OLD_DEFAULT = (96, 12, "gauss")
GAUSS_DEFAULT = (160, 40, "gauss")
#: a derivative smaller than this fraction of its row's largest is measured against that fraction of
#: the row: its own relative error says nothing about the modes (bumblebee Z_q is 1e-3 of Z_w)
ROW_FLOOR = 0.1
#: the criterion the defaults are chosen for (and tests/test_derivatives/test_convergence.py checks)
TOLERANCE = 0.005


def relative_errors(d: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Relative error of the nine derivatives ``d`` against ``ref`` (rows X, Z, M), with the row floor."""
    d, ref = np.asarray(d, float), np.asarray(ref, float)
    row = np.repeat(np.max(np.abs(ref.reshape(3, 3)), axis=1), 3)
    return np.abs(d - ref) / np.maximum(np.abs(ref), ROW_FLOOR * row)


def analysis(name: str, n_time: int, n_span: int, span_rule: str = "breakpoints", start=None, reference=False):
    """Trimmed derivatives (nondimensional, in NAMES order), sorted eigenvalues, the resolution check's
    largest estimate and the trimmed flyer, at one grid. ``start``: a trimmed flyer to start the trim
    from; ``reference``: skip the resolution check (not needed there, and not free on a fine grid)."""
    be = QuasiSteadyBackend(n_time, n_span, allow_large=True, span_rule=span_rule)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the coarse grids warn, as they should; the table says by how much
        tr = trim(start if start is not None else load_model(name), be)
        sc = ReferenceScales.from_flyer(tr.flyer)
        d = estimate_derivatives(tr.flyer, be, scales=sc, resolution_study=not reference)
    D = np.array([d.nondimensional[k] for k in NAMES])
    ev = np.sort_complex(np.linalg.eigvals(system_matrix(d.nondimensional, sc.m_plus, sc.Iy_plus, sc.g_plus)))
    check = max(d.resolution_study.values()) if d.resolution_study else float("nan")
    return D, ev, check, tr.flyer


def _cell(D, ev, ref_D, ref_ev) -> str:
    e = relative_errors(D, ref_D)
    ee = np.max(np.abs(ev - ref_ev) / np.abs(ref_ev))
    return f"{e.max():.2%} ({NAMES[int(e.argmax())]}); {ee:.2%}"


def study(models=None):
    """Per model: the two earlier defaults, the default and the 4x reference, each trimmed on its own."""
    nt, ns = DEFAULT_N_TIME, DEFAULT_N_SPAN
    rows = []
    for name in models or builtin_models():
        old = analysis(name, *OLD_DEFAULT)
        gauss = analysis(name, *GAUSS_DEFAULT)
        default = analysis(name, nt, ns)
        ref = analysis(name, 4 * nt, 4 * ns, start=default[3], reference=True)  # trim warm-started, same tolerance
        rows.append((name, old, gauss, default, ref))
    return rows


def convergence() -> str:
    """The markdown section (a table and its legend)."""
    nt, ns = DEFAULT_N_TIME, DEFAULT_N_SPAN
    out = [f"| model | {OLD_DEFAULT[0]} x {OLD_DEFAULT[1]} Gauss (first default) | {GAUSS_DEFAULT[0]} x "
           f"{GAUSS_DEFAULT[1]} Gauss (second default) | **{nt} x {ns} breakpoints (default)** | "
           f"resolution check at the default ({max(8, nt // 2)} x {max(2, ns // 2)}) |",
           "|---|---|---|---|---|"]
    worst = 0.0
    for name, old, gauss, default, ref in study():
        worst = max(worst, relative_errors(default[0], ref[0]).max())
        out.append(f"| {name} | {_cell(old[0], old[1], ref[0], ref[1])} | {_cell(gauss[0], gauss[1], ref[0], ref[1])} "
                   f"| {_cell(default[0], default[1], ref[0], ref[1])} | {default[2]:.2%} |")
    out += ["",
            f"Each cell: the largest relative error of the nine derivatives (which one), then of the four "
            f"eigenvalues, against a reference grid of {4 * nt} x {4 * ns} with the breakpoint rule (four "
            f"times the default in n_time and n_span); every grid is trimmed on its own. Gauss: one "
            f"Gauss rule of n_span points over the span (span_rule='gauss'); breakpoints: the span split "
            f"at the kinks of the integrand, n_span equal pieces, two points per piece. A derivative smaller than "
            f"{ROW_FLOOR:g} of its row's largest is measured against that {ROW_FLOOR:g}. The last column is "
            f"the resolution check every analysis reports: its largest estimated error, the change of a "
            f"derivative when n_time and n_span are halved (same trim) divided by 3. Largest error at the "
            f"default: {worst:.2%} (criterion {TOLERANCE:.1%})."]
    return "\n".join(out)


SECTIONS = {"convergence": convergence}

if __name__ == "__main__":
    print(convergence())
