"""Hover trim: kinematic controls that give X = 0, Z = -m g, M = 0 about the CG (004, section 2.1).

Newton iteration on the control-effectiveness matrix (002, eqs. 8-9): the matrix starts from forward
differences and is kept current by Broyden's rank-one update, so a trim costs a few backend calls;
it is re-formed by central differences when an update stalls, and once more at the trimmed state
for the reported matrix. When Newton stalls (a nearly singular matrix, a step the 15-deg cap starves),
scipy's trust-region least squares takes over from the best point and Newton polishes its result;
if that also fails, the error says why and what the controls could reach at best.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from models.backends import HOVER, Backend, FlightState, get_backend
from models.errors import TrimError
from models.flyer import Flyer, parse_control

FORCE_TOLERANCE = 1e-9  # force residual below 1e-9 of the weight
MOMENT_TOLERANCE = 1e-9  # moment residual below 1e-9 m g c
CONTROL_STEP = 1e-4  # rad (or relative, for frequency): central-difference step for the effectiveness matrix
BACKTRACK_HALVINGS = 4  # step halvings tried when a freshly differenced matrix still overshoots
MAX_STEP = np.radians(15.0)  # largest Newton move per iteration [rad]; keeps trim on the physical branch
FALLBACK_EVALUATIONS = 60  # backend calls the least-squares fallback may spend
#: hovering needs the cycle-mean force coefficient m g / (rho U^2 S_t / 2) of a flapping wing, 0.5-3 for
#: insects (004's dragonfly 1.44); outside this band the inputs are almost surely in the wrong units
FORCE_COEFFICIENT_BAND = (0.02, 20.0)


class TrimWarning(UserWarning):
    """The trim converged, but to a state a user should look at (e.g. a post-stall branch)."""


@dataclass(frozen=True)
class TrimResult:
    """The trimmed hover reference.

    Attributes
    ----------
    flyer : Flyer
        The trimmed flyer (a new object; the input is unchanged).
    controls : tuple of str
    values : ndarray
        Trimmed control values [rad, Hz for frequency] (first pair each control moves).
    offsets : ndarray
        Change from the untrimmed model [rad, Hz].
    residual : dict
        ``X``, ``Z + m g`` [N] and ``M`` [N m] at the trimmed state.
    loads : ndarray
        Cycle-average ``X, Z`` [N] and ``M`` [N m] at the trim.
    effectiveness : ndarray, shape (3, k)
        d(X, Z, M)/d(control) at the trim [N per rad, N m per rad; per Hz for frequency].
    iterations : int
    evaluations : int
        Backend state evaluations used.
    converged : bool
    wall_s : float
    """

    flyer: Flyer
    controls: tuple
    values: np.ndarray
    offsets: np.ndarray
    residual: dict
    loads: np.ndarray
    effectiveness: np.ndarray
    iterations: int
    evaluations: int
    converged: bool = True
    wall_s: float = 0.0
    message: str = ""


def _scales(flyer: Flyer) -> np.ndarray:
    W = flyer.weight
    return np.array([W, W, W * flyer.wings[0].mean_chord])


def _residual(backend: Backend, flyer: Flyer, state: FlightState) -> tuple[np.ndarray, np.ndarray]:
    loads = backend.evaluate(flyer, [state]).longitudinal()[0]
    target = np.array([0.0, -flyer.weight, 0.0])
    return loads - target, loads


def _step(control: str, flyer: Flyer) -> float:
    return CONTROL_STEP * flyer.frequency if control == "frequency" else CONTROL_STEP


def control_effectiveness(backend: Backend, flyer: Flyer, controls, state: FlightState = HOVER, *,
                          base: np.ndarray | None = None) -> np.ndarray:
    """d(X, Z, M)/d(control), ``(3, k)`` [N, N m per rad or per Hz].

    Central differences; with ``base`` (the loads at ``flyer``) forward differences, half the calls,
    as the starting matrix of the Newton-Broyden iteration, which corrects it as it goes.
    """
    cols = []
    for c in controls:
        h = _step(c, flyer)
        plus = backend.evaluate(flyer.with_control(c, h), [state]).longitudinal()[0]
        if base is not None:
            cols.append((plus - base) / h)
            continue
        minus = backend.evaluate(flyer.with_control(c, -h), [state]).longitudinal()[0]
        cols.append((plus - minus) / (2 * h))
    return np.array(cols).T


def trim(flyer: Flyer, backend: Backend | str = "quasi-steady", controls=None, *,
         state: FlightState = HOVER, max_iterations: int = 40) -> TrimResult:
    """Trim ``flyer`` for hover by moving ``controls`` (default: the model's ``[trim] controls``).

    Raises
    ------
    TrimError
        When the residuals do not fall below the tolerances; carries the last controls and residuals.
    """
    t0 = time.perf_counter()
    backend = get_backend(backend)
    controls = tuple(controls or flyer.trim_controls)
    for c in controls:
        parse_control(c, len(flyer.wings))
    if len(controls) != 3:
        raise TrimError(f"hover trim needs exactly three controls for X, Z and M; got {list(controls)}",
                        controls={}, residual=None, iterations=0)
    _check_force_level(flyer)
    n0 = getattr(backend, "evaluations", 0)
    scale = _scales(flyer)
    tol = np.array([FORCE_TOLERANCE, FORCE_TOLERANCE, MOMENT_TOLERANCE])
    res, loads = _residual(backend, flyer, state)
    J = control_effectiveness(backend, flyer, controls, state, base=loads)
    offsets, res, loads, J, it, reason = _newton(backend, flyer, controls, state, np.zeros(3), res, loads, J,
                                                 scale, tol, max_iterations)
    best = None
    if not np.all(np.abs(res) / scale <= tol):
        # Newton stalled or ran out: trust-region least squares from the best point, then Newton again
        best = _least_squares(backend, flyer, controls, state, offsets, scale)
        if best is not None and np.linalg.norm(best[1] / scale) < np.linalg.norm(res / scale):
            offsets, res, loads = best
            J = control_effectiveness(backend, flyer.with_controls(controls, offsets), controls, state)
            offsets, res, loads, J, it2, reason = _newton(backend, flyer, controls, state, offsets, res, loads, J,
                                                          scale, tol, max_iterations)
            it += it2
    current = flyer.with_controls(controls, offsets)
    converged = bool(np.all(np.abs(res) / scale <= tol))
    values = np.array([current.control_value(c) for c in controls])
    residual = {"X": float(res[0]), "Z": float(res[1]), "M": float(res[2])}
    if not converged:
        raise _failure(flyer, controls, values, res, scale, it, reason, J)
    J = control_effectiveness(backend, current, controls, state)
    _warn_post_stall(flyer, controls, J)
    return TrimResult(current, controls, values, offsets, residual, loads, J, it,
                      getattr(backend, "evaluations", 0) - n0, converged, time.perf_counter() - t0)


def _newton(backend, flyer, controls, state, offsets, res, loads, J, scale, tol, max_iterations):
    """Newton-Broyden iteration from ``offsets``; returns the last accepted point and why it stopped."""
    it = 0
    stall = 0
    reason = "converged"
    while np.any(np.abs(res) / scale > tol):
        if it >= max_iterations:
            reason = f"the iteration limit ({max_iterations}) was reached"
            break
        it += 1
        current = flyer.with_controls(controls, offsets)
        try:
            dx = -np.linalg.solve(J / scale[:, None], res / scale)
        except np.linalg.LinAlgError:
            J = control_effectiveness(backend, current, controls, state)
            dx = -np.linalg.lstsq(J / scale[:, None], res / scale, rcond=None)[0]
        if not np.all(np.isfinite(dx)) or not np.any(dx):
            reason = "the controls have no effect on some residual (no Newton step exists)"
            break
        big = np.max(np.abs(dx[[c != "frequency" for c in controls]]), initial=0.0)
        if big > MAX_STEP:
            dx *= MAX_STEP / big
        trial = flyer.with_controls(controls, offsets + dx)
        new_res, new_loads = _residual(backend, trial, state)
        worse = np.linalg.norm(new_res / scale) > np.linalg.norm(res / scale)
        if worse and stall == 1:
            # the fresh matrix still overshoots: backtrack along the Newton direction (halving)
            for _ in range(BACKTRACK_HALVINGS):
                dx = 0.5 * dx
                trial = flyer.with_controls(controls, offsets + dx)
                new_res, new_loads = _residual(backend, trial, state)
                worse = np.linalg.norm(new_res / scale) > np.linalg.norm(res / scale)
                if not worse:
                    break
        if worse:
            stall += 1
            if stall > 2:
                reason = "no Newton step reduced the residual, even with a fresh matrix and backtracking"
                break
            # the secant model went stale: re-form the matrix by differences and retry
            J = control_effectiveness(backend, current, controls, state)
            continue
        stall = 0
        # Broyden's good update keeps the effectiveness matrix current without extra calls
        J = J + np.outer(new_res - res - J @ dx, dx) / (dx @ dx)
        offsets = offsets + dx
        res, loads = new_res, new_loads
    return offsets, res, loads, J, it, reason


def _least_squares(backend, flyer, controls, state, offsets, scale):
    """scipy's trust-region reflective least squares on the scaled residual (a bounded budget of calls).

    Returns ``(offsets, residual, loads)`` at its best point, or None when the backend fails there."""
    memo = {}

    def fun(x):
        key = tuple(np.round(x, 15))
        if key not in memo:
            memo[key] = _residual(backend, flyer.with_controls(controls, x), state)
        return memo[key][0] / scale

    from scipy.optimize import least_squares  # here, not at start-up: only this fallback needs scipy.optimize

    x_scale = np.array([0.1 * flyer.frequency if c == "frequency" else math.radians(10.0) for c in controls])
    step = np.array([_step(c, flyer) for c in controls])
    try:
        sol = least_squares(fun, offsets, method="trf", x_scale=x_scale, diff_step=step / np.maximum(np.abs(offsets), 1.0),
                            max_nfev=FALLBACK_EVALUATIONS, xtol=1e-12, ftol=1e-15, gtol=1e-15)
    except Exception:  # a backend failure inside the search: keep the Newton result
        return None
    res, loads = memo.get(tuple(np.round(sol.x, 15))) or _residual(backend, flyer.with_controls(controls, sol.x), state)
    return sol.x, res, loads


def _check_force_level(flyer: Flyer) -> None:
    """Refuse inputs whose hover needs an impossible force coefficient (a unit slip, usually)."""
    from .scales import ReferenceScales

    sc = ReferenceScales.from_flyer(flyer)
    need = flyer.weight / sc.force
    lo, hi = FORCE_COEFFICIENT_BAND
    if not lo <= need <= hi:
        raise TrimError(
            f"hovering {flyer.name!r} needs a cycle-mean force coefficient m g / (rho U^2 S_t / 2) = {need:.3g}, "
            f"outside the {lo:g}-{hi:g} any flapping wing can give (insects 0.5-3): check the units of body.mass "
            "[kg], wings[i].length and mean_chord [m], stroke_amplitude [deg] and frequency [Hz] "
            f"(U = {sc.U_ref:.3g} m/s, S_t = {sc.S_ref:.3g} m^2, m g = {flyer.weight:.3g} N)",
            controls={}, residual=None, iterations=0, reason="implausible force level")


def _display(control: str, value: float) -> str:
    return f"{control} = {value:.4g} Hz" if control == "frequency" else f"{control} = {math.degrees(value):.4g} deg"


def _failure(flyer, controls, values, res, scale, it, reason, J) -> TrimError:
    """The TrimError of a failed trim: where it stopped, why, and what the controls can do there."""
    rel = res / scale
    sv = np.linalg.svd(J / scale[:, None], compute_uv=False) if J is not None else np.array([])
    hint = ""
    if sv.size and sv[-1] < 1e-3 * sv[0]:
        hint = (" The scaled control-effectiveness matrix is nearly singular there (singular values "
                + ", ".join(f"{x:.3g}" for x in sv) + "): the controls cannot move X, Z and M independently;"
                " try other controls (e.g. stroke_amplitude or frequency for the vertical force).")
    elif np.max(np.abs(rel)) > 1e-3:
        hint = (" The smallest residual the controls reached is the one above: they may lack the authority to "
                "trim this flyer (e.g. too little lift at any angle of attack); try other controls such as "
                "stroke_amplitude or frequency, or check the model.")
    return TrimError(
        f"trim of {flyer.name!r} did not converge after {it} iterations ({reason}): residual X = {res[0]:.3e} N "
        f"({rel[0]:+.2%} of m g), Z + m g = {res[1]:.3e} N ({rel[1]:+.2%}), M = {res[2]:.3e} N m "
        f"({rel[2]:+.2%} of m g c; weight {flyer.weight:.3e} N); controls "
        + ", ".join(_display(c, v) for c, v in zip(controls, values)) + "." + hint,
        controls=dict(zip(controls, values)), residual={"X": float(res[0]), "Z": float(res[1]), "M": float(res[2])},
        iterations=it, reason=reason, effectiveness=J,
    )


def _warn_post_stall(flyer: Flyer, controls, J: np.ndarray) -> None:
    """Warn when the trimmed wing is on the far side of its lift peak: there raising the mean angle of
    attack lowers the vertical force, and a second, lower-angle hover usually exists."""
    if "aoa_mean" in controls:
        dlift = -J[1, list(controls).index("aoa_mean")]  # d(upward force)/d(aoa_mean) [N per rad]
        if dlift < 0:
            warnings.warn(
                f"trim of {flyer.name!r} found a post-stall hover: raising aoa_mean lowers the vertical force "
                f"there ({dlift:.3g} N per rad); a second hover at a lower angle of attack may exist (start the "
                "model from a lower aoa_downstroke/aoa_upstroke to find it)", TrimWarning, stacklevel=3)
