"""docs/uvlm.md: the dragonfly with the ``uvlm`` backend at its defaults (trim, derivatives, step study,
modes), as ``flapstab analyze dragonfly --backend uvlm`` reports them.

Slow: several minutes (9 min without numba on a shared two-core machine). These sections are in
``SLOW_SECTIONS``: ``python docs/generate.py`` (and ``--check``, which CI runs) keeps their committed
text; ``python docs/generate.py --slow`` recomputes them.
"""

from __future__ import annotations

from functools import lru_cache

NAMES = ("X_u", "X_w", "X_q", "Z_u", "Z_w", "Z_q", "M_u", "M_w", "M_q")


@lru_cache(maxsize=1)
def dragonfly():
    from models.backends import get_backend
    from stability.analysis import analyze

    return analyze("dragonfly", get_backend("uvlm"))


def _z(z: complex) -> str:
    return f"{z.real:.3f} +- {abs(z.imag):.3f}i" if z.imag else f"{z.real:.3f}"


def dragonfly_section() -> str:
    import math

    r = dragonfly()
    d, study = r.derivatives.nondimensional, r.derivatives.step_study
    tr = r.trim
    controls = ", ".join(f"{c} {v if c == 'frequency' else math.degrees(v):.2f}" for c, v in zip(tr.controls, tr.values))
    rows = ["| derivative | " + " | ".join(NAMES) + " |", "|---|" + "---|" * len(NAMES),
            "| value | " + " | ".join(f"{d[k]:.3f}" for k in NAMES) + " |",
            "| step study | " + " | ".join(f"{study[k]:.2%}" for k in NAMES) + " |"]
    modes = ", ".join(f"{m.name} `{_z(m.eigenvalues[0])}`" for m in r.modal.modes)
    return (f"Trim: {'converged' if tr.converged else 'NOT converged'} in {tr.iterations} iterations, controls "
            f"{controls} (deg; Hz for frequency).\n\n" + "\n".join(rows) + f"\n\nModes per wingbeat: {modes}.\n")


SLOW_SECTIONS = {"uvlm-dragonfly": dragonfly_section}
