"""docs/physics.md (outside its convergence section): the built-in dragonfly's derivatives and modes,
the effect of the skewed-wake inflow against Sun & Xiong's (2005) CFD, and the cross-derivative ratios
(quasi-steady backend at its defaults; a few seconds)."""

from __future__ import annotations

from functools import lru_cache

from derivatives.estimator import NAMES  # the nine derivatives, in their order


@lru_cache(maxsize=None)
def result(model: str, inflow: str | None = None):
    from models.backends import get_backend
    from stability.analysis import analyze

    return analyze(model, get_backend("quasi-steady", **({"inflow": inflow} if inflow else {})))


def _z(z: complex) -> str:
    return f"{z.real:.4g} +- {abs(z.imag):.4g}i" if z.imag else f"{z.real:.3g}"


def dragonfly() -> str:
    r = result("dragonfly")
    d = r.derivatives.nondimensional
    study = r.derivatives.step_study
    rows = ["| derivative | " + " | ".join(NAMES) + " |", "|---|" + "---|" * len(NAMES),
            "| nondimensional | " + " | ".join(f"{d[k]:.3f}" for k in NAMES) + " |",
            "| step study | " + " | ".join(f"{study[k]:.1e}" for k in NAMES) + " |"]
    u = result("dragonfly", "uniform").derivatives.nondimensional
    uni = ", ".join(f"{k} {u[k]:.3f}" for k in ("X_u", "Z_u", "Z_w", "M_u", "M_w", "M_q"))
    modes = []
    for m in r.modal.modes:
        text = f"{m.name} `{_z(m.eigenvalues[0])}`"
        if m.time_to_double_wingbeats is not None:
            text += f" (time to double {m.time_to_double_wingbeats:.3g} wingbeats"
            if m.eigenvalues_per_s is not None:
                text += f", {m.time_to_double_wingbeats * r.reference.t_ref:.2g} s"
            if m.period_wingbeats is not None:
                text += f"; period {m.period_wingbeats:.3g} wingbeats"
            text += ")"
        modes.append(text)
    return ("\n".join(rows) + f"\n\n(With 000's uniform inflow, `inflow=\"uniform\"`: `{uni}`.) Modes per wingbeat: "
            + ", ".join(modes) + ".\n")


def skewed_wake() -> str:
    from stability.validation import SUN_XIONG_2005

    skew = result("bumblebee").derivatives.nondimensional
    uni = result("bumblebee", "uniform").derivatives.nondimensional
    cfd = SUN_XIONG_2005
    zw = abs(skew["Z_w"] / cfd["Z_w"] - 1)
    return (f"Against Sun & Xiong's (2005) CFD derivatives of the hovering bumblebee it raises the quasi-steady "
            f"`M_u` from {uni['M_u'] / cfd['M_u']:.2f} to {skew['M_u'] / cfd['M_u']:.2f} of the CFD value "
            f"(`M_q`: {skew['M_q'] / cfd['M_q']:.2f}), with `Z_w` within {zw:.0%} of the CFD's.\n")


def cross_ratios() -> str:
    bee = result("bumblebee").derivatives.nondimensional
    fly = result("dragonfly").derivatives.nondimensional
    return (f"`|Z_u/Z_w|` {abs(bee['Z_u'] / bee['Z_w']):.2f} and `|M_w/M_u|` {abs(bee['M_w'] / bee['M_u']):.2f} for the "
            f"bumblebee, against {abs(fly['Z_u'] / fly['Z_w']):.2f} and {abs(fly['M_w'] / fly['M_u']):.2f} for the "
            "dragonfly.\n")


SECTIONS = {"physics-dragonfly": dragonfly, "physics-skewed-wake": skewed_wake, "physics-cross-ratios": cross_ratios}
