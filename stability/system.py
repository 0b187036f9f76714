"""The longitudinal system matrix of the averaged model (004, eqs. 1-3) and its state-space form."""

from __future__ import annotations

import numpy as np

from derivatives.estimator import Derivatives
from derivatives.scales import ReferenceScales

STATES = ("u", "w", "q", "theta")


def system_matrix(d: dict, m_plus: float, Iy_plus: float, g_plus: float) -> np.ndarray:
    """Nondimensional system matrix, state ``(u+, w+, q+, theta)`` (004, eq. 3).

    Parameters
    ----------
    d : dict
        Nondimensional derivatives ``X_u ... M_q``.
    m_plus, Iy_plus, g_plus : float
        ``m+``, ``I_y+``, ``g+`` (docs/axes-and-scales.md).
    """
    return np.array([
        [d["X_u"] / m_plus, d["X_w"] / m_plus, d["X_q"] / m_plus, -g_plus],
        [d["Z_u"] / m_plus, d["Z_w"] / m_plus, d["Z_q"] / m_plus, 0.0],
        [d["M_u"] / Iy_plus, d["M_w"] / Iy_plus, d["M_q"] / Iy_plus, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ])


def dimensional_system_matrix(d: dict, mass: float, pitch_inertia: float, gravity: float) -> np.ndarray:
    """Dimensional system matrix, state ``(u [m/s], w [m/s], q [rad/s], theta [rad])`` (004, eq. 1)."""
    return np.array([
        [d["X_u"] / mass, d["X_w"] / mass, d["X_q"] / mass, -gravity],
        [d["Z_u"] / mass, d["Z_w"] / mass, d["Z_q"] / mass, 0.0],
        [d["M_u"] / pitch_inertia, d["M_w"] / pitch_inertia, d["M_q"] / pitch_inertia, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ])


def nondimensional_matrix(derivs: Derivatives, scales: ReferenceScales) -> np.ndarray:
    """004, eq. 3 from labelled derivatives and the flyer's scales."""
    return system_matrix(derivs.nondimensional, scales.m_plus, scales.Iy_plus, scales.g_plus)


def to_statespace(system, B=None, *, inputs=None, dimensional: bool = False, backend=None):
    """``control.StateSpace`` with named states ``u+, w+, q+, theta`` (or ``u, w, q, theta``) and all
    states as outputs.

    Parameters
    ----------
    system : ndarray (4, 4) or StabilityResult
        The system matrix, or an analysis whose matrix is used (``A``, or ``A_dimensional``).
    B : ndarray (4, k) or ControlDerivatives, optional
        Input matrix [per rad of each control] (see :mod:`stability.control_design`). Default: for an
        analysis of a model, the control derivatives of its trimmed flyer with the four inputs of Sun &
        Wang (2007), labelled by control name; for a bare matrix, no inputs at all (the free response:
        ``control.initial_response`` works, a step or forced response needs ``B``).
    inputs : sequence of str, optional
        Input names (default: the control names, or ``u0, u1, ...`` for a bare ``B`` array).
    dimensional : bool
        Use the dimensional matrices (SI states and inputs in rad) of an analysis.
    backend : str or Backend, optional
        Backend for the control derivatives of an analysis (default: the analysis's).

    Raises
    ------
    AnalysisError
        For an analysis of a derivative table without ``B``: it carries no control derivatives.
    """
    import control  # python-control; imported here so the core loads without it until needed

    from models.errors import AnalysisError

    A = system
    if not isinstance(system, np.ndarray) and hasattr(system, "modal"):  # a StabilityResult
        A = system.A_dimensional if dimensional else system.A
        if A is None:
            raise AnalysisError("this analysis has no dimensional system matrix (a derivative table)")
        if B is None:
            if system.flyer is None or system.trim is None:
                raise AnalysisError("a derivative table carries no control derivatives: pass the input matrix B "
                                    "(4 x k, per rad of each control) to give the state-space system inputs")
            from .control_design import control_derivatives

            B = control_derivatives(system, backend)
    A = np.asarray(A, dtype=float)
    if hasattr(B, "controls") and hasattr(B, "B"):  # ControlDerivatives: labelled inputs
        cd = B
        inputs = list(inputs or cd.controls)
        if dimensional:
            sc = getattr(system, "reference", None)
            if sc is None or not hasattr(sc, "mass"):
                raise AnalysisError("dimensional inputs need the analysis's mass and inertia")
            D = np.asarray(cd.dimensional, dtype=float)
            B = np.vstack([D[0] / sc.mass, D[1] / sc.mass, D[2] / sc.pitch_inertia, np.zeros(D.shape[1])])
        else:
            B = cd.B
    B = np.zeros((4, 0)) if B is None else np.asarray(B, dtype=float)
    if B.ndim != 2 or B.shape[0] != 4:
        raise ValueError(f"B must be a 4 x k input matrix; got shape {B.shape}")
    inputs = list(inputs or [f"u{i}" for i in range(B.shape[1])])
    if len(inputs) != B.shape[1]:
        raise ValueError(f"{len(inputs)} input names for {B.shape[1]} columns of B")
    names = [s if dimensional else (s + "+" if s != "theta" else s) for s in STATES]
    return control.ss(A, B, np.eye(4), np.zeros((4, B.shape[1])), states=names, outputs=names, inputs=inputs)
