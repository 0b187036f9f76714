"""Convergence of the quasi-steady backend's derivatives and eigenvalues with its resolution.

Generates the section between ``<!-- generated: convergence -->`` and ``<!-- end generated:
convergence -->`` of docs/physics.md: every built-in model is trimmed and differentiated at several
grids (n_time x n_span), each grid with its own trim, and compared with a reference four times finer
in both than the default. ``python docs/scripts/convergence.py`` prints the markdown.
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

#: the resolution before the study (n_time, n_span)
OLD_DEFAULT = (96, 12)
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


def analysis(name: str, n_time: int, n_span: int, start=None):
    """Trimmed derivatives (nondimensional, in NAMES order), sorted eigenvalues, the resolution check's
    largest change and the trimmed flyer, at one grid. ``start``: a trimmed flyer to start the trim from."""
    be = QuasiSteadyBackend(n_time, n_span, allow_large=True)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the coarse grids warn, as they should; the table says by how much
        tr = trim(start if start is not None else load_model(name), be)
        sc = ReferenceScales.from_flyer(tr.flyer)
        d = estimate_derivatives(tr.flyer, be, scales=sc)
    D = np.array([d.nondimensional[k] for k in NAMES])
    ev = np.sort_complex(np.linalg.eigvals(system_matrix(d.nondimensional, sc.m_plus, sc.Iy_plus, sc.g_plus)))
    check = max(d.resolution_study.values()) if d.resolution_study else float("nan")
    return D, ev, check, tr.flyer


def _cell(D, ev, ref_D, ref_ev) -> str:
    e = relative_errors(D, ref_D)
    ee = np.max(np.abs(ev - ref_ev) / np.abs(ref_ev))
    return f"{e.max():.2%} ({NAMES[int(e.argmax())]}); {ee:.2%}"


def study(models=None):
    """Rows of the table: per model, the grids' errors against the 4x reference."""
    nt, ns = DEFAULT_N_TIME, DEFAULT_N_SPAN
    grids = [OLD_DEFAULT, (max(8, nt // 2), max(2, ns // 2)), (nt, ns), (2 * nt, 2 * ns)]
    rows = []
    for name in models or builtin_models():
        res = {g: analysis(name, *g) for g in grids}
        ref = analysis(name, 4 * nt, 4 * ns, start=res[(2 * nt, 2 * ns)][3])  # warm-started trim, same tolerance
        rows.append((name, res, ref))
    return grids, rows


def convergence() -> str:
    """The markdown section (a table and its legend)."""
    grids, rows = study()
    nt, ns = DEFAULT_N_TIME, DEFAULT_N_SPAN
    label = {OLD_DEFAULT: "{} x {} (old default)", (nt, ns): "**{} x {} (default)**",
             (max(8, nt // 2), max(2, ns // 2)): "{} x {} (resolution check)"}
    head = [label.get(g, "{} x {}").format(*g) for g in grids]
    out = ["| model | " + " | ".join(head) + " | resolution check at the default |",
           "|---|" + "---|" * (len(grids) + 1)]
    worst = 0.0
    for name, res, ref in rows:
        cells = [_cell(res[g][0], res[g][1], ref[0], ref[1]) for g in grids]
        worst = max(worst, relative_errors(res[(nt, ns)][0], ref[0]).max())
        out.append(f"| {name} | " + " | ".join(cells) + f" | {res[(nt, ns)][2]:.2%} |")
    out += ["",
            f"Each cell: the largest relative error of the nine derivatives (which one), then of the four "
            f"eigenvalues, against a reference grid of {4 * nt} x {4 * ns} (four times the default in "
            f"n_time and n_span); every grid is trimmed on its own. A derivative smaller than "
            f"{ROW_FLOOR:g} of its row's largest is measured against that {ROW_FLOOR:g}. The last column is "
            f"the resolution check every analysis reports (the largest change of a derivative when "
            f"n_time and n_span are halved, at the same trim). Largest error at the default: "
            f"{worst:.2%} (criterion {TOLERANCE:.1%})."]
    return "\n".join(out)


SECTIONS = {"convergence": convergence}

if __name__ == "__main__":
    print(convergence())
