"""Derivatives from an external solver (CFD code, robotic wing in a tank): the runs to make and the
ingest of their force histories.

Three steps (docs/external-solvers.md):

1. :func:`cases_document` describes the 13 runs the central differences of
   :func:`derivatives.estimator.perturbation_states` need (base, +/- steps in ``u+, w+, q+``, and the
   same at half step for the step study) about a hover trimmed by a flapstab backend, with the
   trimmed kinematics of every wing pair, the reference scales, the frames and sign conventions.
   :func:`fill_case_files` writes the result files from a flapstab backend instead of a solver (for
   demonstrations and tests).
2. The solver writes one CSV per case (``t, X, Z, M`` in stability axes about the CG, several
   wingbeats; optional per-pair columns ``X_pair<i>, Z_pair<i>, M_pair<i>``); :func:`read_result_file`
   validates it.
3. :func:`analyze_case` checks each history is converged (mean of the last wingbeat against the one
   before, as 001, appendix B, Table 3 reports it) and averages the last whole wingbeats;
   :func:`ingest` turns the 13 averages into :class:`~derivatives.estimator.Derivatives` with the steps
   recorded in ``cases.json`` (through :func:`derivatives.estimator.derivatives_from_loads`).

:class:`ExternalBackend` makes the results an ordinary backend: it returns the cycle-average loads of the
cases for the matching flight states.

This module returns file contents and data objects; it neither prints nor writes files (the command line
in ``reports`` writes them atomically).
"""

from __future__ import annotations

import json
import math
import re
import time
import warnings
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Sequence

import numpy as np

from models.backends import HOVER, BaseBackend, CycleLoads, FlightState, WingbeatHistory
from models.errors import BackendError, ModelFileError, plain
from models.flyer import Flyer
from models.kinematics import FourierSeries

from .estimator import (COLS, DEFAULT_STEP, NAMES, ROWS, STEP_STUDY_FLOOR, STEP_STUDY_WARNING, Derivatives,
                        StepStudyWarning, derivatives_from_loads, perturbation_states)
from .scales import ReferenceScales
from .trim import TrimResult

CASES_FORMAT = "flapstab-cases/1"
CASES_FILE = "cases.json"
RESULT_COLUMNS = ("t", "X", "Z", "M")
PAIR_COLUMN = re.compile(r"^([XZM])_pair(\d+)$")
#: refuse a history whose last-wingbeat mean moved by more than 1% against the wingbeat
#: before (001, appendix B, Table 3 reports the same cycle-to-cycle comparison); forces are measured
#: against the weight m g and the moment against m g c (the trim's scales), since X and M vanish at hover
DEFAULT_TOLERANCE = 0.01
DEFAULT_CYCLES = 1  # wingbeats averaged (the last ones), as 001 takes the final cycle
DEFAULT_FILL_CYCLES = 5  # wingbeats written by --fill-with: 001, appendix B, runs five cycles
#: samples per wingbeat of the angle histories in cases.json (one per degree of phase); the parametric
#: or Fourier parameters beside them are exact
ANGLE_SAMPLES = 360
#: a wingbeat window [k T, (k+1) T] counts as covered when its edges lie within this fraction of a
#: period of the first and last samples: absorbs the round-off of times written with ~10 digits
TIME_TOLERANCE = 1e-6
#: a flight state matches a case when u, w (v, freestream) agree within this fraction of U_ref and the
#: rates within this fraction of 1/t_ref: 1e-7 of the default step, far above JSON round-off (~1e-16)
STATE_TOLERANCE = 1e-9
#: the kinematics of a flyer match the cases when every sampled angle agrees within this [rad] and
#: the frequency, roots and lengths within this relative amount: far below any physical change, far
#: above the round-off of angles stored in degrees (~1e-16 rad)
KINEMATICS_TOLERANCE = 1e-9
#: largest cases.json read [bytes]: flapstab writes about 70 kB per wing pair (the angle histories)
MAX_CASES_BYTES = 16 << 20
#: largest result file read [bytes]: a million rows of t, X, Z, M at full precision; a longer history
#: is resampled (or its early wingbeats dropped) before ingest
MAX_RESULT_BYTES = 64 << 20
#: most data rows of a result file (ten wingbeats at 100000 time steps each)
MAX_RESULT_ROWS = 1_000_000
#: most entries of cases.json's case list (a step study needs 13) and of the wing pairs
MAX_CASES = 100
MAX_PAIRS = 16
#: most angle samples per wingbeat recorded in cases.json (flapstab writes 360)
MAX_ANGLE_SAMPLES = 100_000
#: integers of more digits are refused while cases.json is parsed (no SI quantity needs them; Python
#: refuses to convert more than 4300 digits, and big ones overflow float conversion)
_MAX_INT_DIGITS = 40
#: the name of the model file copied into a cases directory by 'flapstab cases', so that the directory
#: holds all it needs and ingest never reads a model outside it
MODEL_FILE = "model.toml"
ANGLES = ("positional", "pitch", "deviation")
_ANGLE_FIELDS = {"stroke_plane_angle", "stroke_amplitude", "mean_stroke_angle", "aoa_downstroke",
                 "aoa_upstroke", "phase", "aoa_shift"}


class ResultFileError(ModelFileError):
    """A ``cases.json`` or result file is missing or malformed; names the file and, where it applies,
    the line."""

    def __init__(self, message: str, *, file=None, line: int | None = None, key: str | None = None, problems=()):
        self.line = line
        where = f"line {line}: " if line is not None else ""
        super().__init__(where + message, file=None if file is None else str(file), key=key, problems=problems)


class NotConvergedError(ResultFileError):
    """The mean of the last wingbeat moved by more than the tolerance against the wingbeat before."""


class ConvergenceWarning(UserWarning):
    """The cycle-to-cycle change of the case means is large against the perturbation response."""


# -- case definitions ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class Case:
    """One run: the base hover or a perturbed state.

    Attributes
    ----------
    id : str
        Case id; the solver writes ``<id>.csv``.
    role : str
        ``"base"``, ``"derivative"`` (full step) or ``"step-study"`` (half step).
    variable : str or None
        Perturbed variable ``u``, ``w`` or ``q`` (None for the base).
    sign : int
        +1 or -1 (0 for the base).
    step : float
        Nondimensional step of this case (0 for the base).
    state : FlightState
        The flight state, SI.
    file : str
        Result file name, relative to the cases directory.
    """

    id: str
    role: str
    variable: str | None
    sign: int
    step: float
    state: FlightState
    file: str


def case_ids(step: float = DEFAULT_STEP) -> list[tuple[str, str, str | None, int, float]]:
    """``(id, role, variable, sign, step)`` in the order of :func:`perturbation_states`."""
    out = [("base", "base", None, 0, 0.0)]
    for h, suffix, role in ((step, "", "derivative"), (0.5 * step, "_half", "step-study")):
        for col in COLS:
            for sgn, word in ((1, "plus"), (-1, "minus")):
                out.append((f"{col}_{word}{suffix}", role, col, sgn, h))
    return out


def make_cases(scales: ReferenceScales, step: float, base: FlightState = HOVER) -> tuple[Case, ...]:
    """The 13 cases of :func:`perturbation_states` with their ids and result files."""
    states = perturbation_states(scales, step, base)
    return tuple(Case(i, role, var, sgn, h, s, f"{i}.csv")
                 for (i, role, var, sgn, h), s in zip(case_ids(step), states))


def _state_dict(s: FlightState) -> dict:
    return {"u": s.u, "w": s.w, "q": s.q, "v": s.v, "p": s.p, "r": s.r, "freestream": list(map(float, s.freestream))}


def _state_text(s: FlightState) -> str:
    text = f"u = {s.u:.6g} m/s, w = {s.w:.6g} m/s, q = {s.q:.6g} rad/s"
    if s.v or s.p or s.r or any(s.freestream):
        text += f", v = {s.v:.6g} m/s, p = {s.p:.6g} rad/s, r = {s.r:.6g} rad/s, freestream = {tuple(s.freestream)} m/s"
    return text


# -- kinematics -----------------------------------------------------------------------------------------

def angles_at(flyer: Flyer, t: np.ndarray) -> dict:
    """Positional, pitch and deviation angles of every pair at times ``t`` [s], ``(P, len(t))`` [rad]."""
    tau = np.asarray(t, dtype=float) * flyer.frequency
    out = {k: [] for k in ANGLES}
    for wing in flyer.wings:
        kin = wing.kinematics
        tw = tau + kin.phase / (2 * np.pi)  # the same shift the backends apply
        out["positional"].append(kin.positional(tw)[0])
        out["pitch"].append(kin.pitch(tw)[0])
        out["deviation"].append(kin.deviation(tw)[0])
    return {k: np.array(v) for k, v in out.items()}


def sample_angles(flyer: Flyer, n: int = ANGLE_SAMPLES) -> tuple[np.ndarray, dict]:
    """Positional, pitch and deviation angles of every pair over one wingbeat.

    Returns
    -------
    t : ndarray, shape (n,)
        Time from the first pair's downstroke start, ``0 .. T (1 - 1/n)`` [s].
    angles : dict of str -> ndarray (P, n)
        ``positional``, ``pitch``, ``deviation`` [rad] (docs/axes-and-scales.md; each pair leads by its phase).
    """
    t = np.arange(n) / (n * flyer.frequency)
    return t, angles_at(flyer, t)


def _deg_list(x) -> list:
    return [float(v) for v in np.degrees(np.asarray(x, dtype=float))]


def _kinematics_parameters(kin) -> dict:
    params = {"kind": kin.kind}
    for f in fields(kin):
        v = getattr(kin, f.name)
        if isinstance(v, FourierSeries):
            params[f.name] = {"mean": math.degrees(v.mean), "cos": _deg_list(v.cos), "sin": _deg_list(v.sin)}
        elif f.name in _ANGLE_FIELDS:
            params[f.name] = math.degrees(v)
        else:
            params[f.name] = v
    if kin.kind == "fourier":
        params["stroke_amplitude"] = math.degrees(kin.stroke_amplitude)
    return params


def kinematics_block(flyer: Flyer, n: int = ANGLE_SAMPLES) -> dict:
    """The ``kinematics`` block of ``cases.json``: geometry, parameters and sampled angles [deg]."""
    t, angles = sample_angles(flyer, n)
    pairs = []
    for p, wing in enumerate(flyer.wings):
        pl = wing.planform
        pairs.append({
            "index": p,
            "name": wing.name,
            "length": wing.length,
            "mean_chord": wing.mean_chord,
            "r2": wing.r2,
            "area": wing.area,
            "root": [float(x) for x in wing.root],
            "planform": {"kind": pl.kind, "r": list(pl.r), "chord": list(pl.chord)},
            "airfoil": wing.airfoil.name,
            "parameters": _kinematics_parameters(wing.kinematics),
            "positional": _deg_list(angles["positional"][p]),
            "pitch": _deg_list(angles["pitch"][p]),
            "deviation": _deg_list(angles["deviation"][p]),
        })
    return {
        "frequency": flyer.frequency,
        "period": 1.0 / flyer.frequency,
        "samples_per_wingbeat": n,
        "t": [float(x) for x in t],
        "pairs": pairs,
        "units": "lengths m, areas m^2, angles deg, t s, frequency Hz, rotation_duration and "
                 "rotation_timing in fractions of the period, planform r in r/R and chord in chord/mean_chord",
    }


def solver_conventions() -> dict:
    """Frames, signs and the meaning of each perturbation, for the solver (docs/external-solvers.md)."""
    return {
        "axes": "stability axes o-xyz fixed to the body at the CG, pitching with it; at the reference "
                "hover x is horizontal forward, y right, z down (004, section 2.1)",
        "loads": "X, Z: aerodynamic force on all wings along x and z [N] (at hover Z is about -m g: lift "
                 "upwards is negative Z); M: pitching moment about the CG, nose-up positive [N m]; "
                 "gravity and inertia of the body are not part of the loads",
        "perturbation": "u, w: the CG moves at constant velocity (u, w) along x, z relative to still air "
                        "(the air meets the body at (-u, -w)); q: the body and the wing roots rotate about "
                        "the CG at the constant pitch rate q (nose-up positive) while the wings flap "
                        "relative to the body; loads are resolved in the body-fixed stability axes",
        "time": "t = 0 where the first pair's kinematics below start their cycle (the start of the "
                "downstroke for parametric kinematics, the origin of the series for Fourier ones) and the "
                "sampled angles start; a wingbeat is [k T, (k+1) T] with T = 1/frequency; later pairs lead "
                "the first by their phase",
        "angles": "per pair, right wing (the left mirrors it in the x-z plane): positional phi, the span's "
                  "angle in the stroke plane from the lateral direction, positive forward; pitch, the "
                  "chord angle from the forward stroke tangent towards the stroke plane's upper normal, "
                  "0-180 deg (angle of attack = pitch in the downstroke, 180 - pitch in the upstroke); "
                  "deviation, out of the stroke plane towards its upper normal; stroke_plane_angle beta "
                  "> 0 tilts the forward part of the plane down; root = right-wing hinge from the CG",
        "nondimensionalisation": "004 eqs. 2-3: u+ = u/U_ref, w+ = w/U_ref, q+ = q t_ref",
        "units": "SI; angles in degrees",
    }


def model_reference(model: str | Path) -> str:
    """What ``cases.json`` records as ``model.reference``: the built-in name, or :data:`MODEL_FILE` for a
    model file (copied into the cases directory by the command, see :func:`model_copy`)."""
    from models.loader import builtin_path

    s = str(model)
    if isinstance(model, str) and "/" not in s and not s.endswith(".toml") and builtin_path(s) is not None:
        return s
    return MODEL_FILE


def model_copy(model: str | Path) -> dict:
    """The files to write beside ``cases.json`` for ``model``: ``{MODEL_FILE: text}`` for a model file,
    nothing for a built-in model (read with the same limits as :func:`models.load_model`)."""
    from models.loader import MAX_FILE_BYTES, read_regular_file

    if model_reference(model) != MODEL_FILE:
        return {}
    return {MODEL_FILE: read_regular_file(model, MAX_FILE_BYTES, what="model file").decode("utf-8-sig")}


def _inside(path: Path, directory: Path) -> Path | None:
    """``path`` with every link resolved if it lies inside ``directory`` (also resolved), else None."""
    try:
        real, top = path.resolve(strict=False), directory.resolve(strict=False)
    except (OSError, RuntimeError):  # a link loop
        return None
    return real if real == top or top in real.parents else None


def read_directory_file(path: Path, directory: Path, max_bytes: int, what: str, encoding: str = "utf-8") -> str:
    """The text of ``path``, a regular file inside ``directory`` of at most ``max_bytes``.

    A link that leads out of the directory is not followed (so nothing of a foreign file is read, nor
    echoed in a message); FIFOs and devices are refused without blocking.

    Raises
    ------
    FileNotFoundError
        When ``path`` does not exist.
    ResultFileError
        Otherwise, naming the file and the limit.
    """
    from models.loader import read_regular_file

    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise FileNotFoundError(str(path))
    real = _inside(path, directory)
    if real is None:
        raise ResultFileError(f"is a link to a file outside the cases directory {directory}; not read (copy the "
                              f"{what} into the directory)", file=path)
    try:
        raw = read_regular_file(real, max_bytes, what=what)
    except ModelFileError as exc:
        raise ResultFileError(exc.detail, file=path) from None
    try:
        return raw.decode(encoding)
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ResultFileError(f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at byte offset {exc.start}); "
                              f"expected a UTF-8 {what}", file=path, line=line) from None


def _trim_block(tr: TrimResult, backend: str, backend_options: dict | None) -> dict:
    def conv(c, v):
        return float(v) if c == "frequency" else math.degrees(v)

    eff = {}
    for j, c in enumerate(tr.controls):
        per = 1.0 if c == "frequency" else math.pi / 180.0
        eff[c] = {k: float(tr.effectiveness[i, j] * per) for i, k in enumerate(ROWS)}
    return {
        "backend": backend,
        "backend_options": dict(backend_options or {}),
        "converged": bool(tr.converged),
        "controls": list(tr.controls),
        "values": {c: conv(c, v) for c, v in zip(tr.controls, tr.values)},
        "offsets": {c: conv(c, v) for c, v in zip(tr.controls, tr.offsets)},
        "residual": {k: float(v) for k, v in tr.residual.items()},
        "loads": {k: float(v) for k, v in zip(ROWS, tr.loads)},
        "iterations": int(tr.iterations),
        "backend_evaluations": int(tr.evaluations),
        "effectiveness": eff,
        "units": "values and offsets in deg (Hz for frequency); residual (Z is Z + m g) and loads in N, N m; "
                 "effectiveness in N and N m per deg (per Hz for frequency)",
    }


def cases_document(tr: TrimResult, *, model: str | Path, trim_backend: str, backend_options: dict | None = None,
                   step: float = DEFAULT_STEP, samples: int = ANGLE_SAMPLES) -> dict:
    """The ``cases.json`` document (format ``flapstab-cases/1``) for a trimmed flyer.

    Parameters
    ----------
    tr : TrimResult
        The trimmed hover (kinematics of the runs).
    model : str or Path
        The model as given to :func:`models.load_model` (recorded to rebuild the trimmed flyer).
    trim_backend : str
        Name of the backend that trimmed it.
    step : float
        Nondimensional step in ``u+, w+, q+`` (as :func:`derivatives.estimate_derivatives`).
    samples : int
        Samples per wingbeat of the angle histories.
    """
    if not (0 < step < 1):
        raise ValueError(f"step must lie in (0, 1) (nondimensional); got {plain(step)}")
    flyer = tr.flyer
    scales = ReferenceScales.from_flyer(flyer)
    cases = []
    for c in make_cases(scales, step):
        s = c.state
        cases.append({
            "id": c.id,
            "role": c.role,
            "variable": c.variable,
            "sign": c.sign,
            "step": c.step,
            "perturbation": {
                "si": {"u": s.u, "w": s.w, "q": s.q},
                "nondimensional": {"u+": s.u / scales.U_ref, "w+": s.w / scales.U_ref, "q+": s.q * scales.t_ref},
                "units": "u, w in m/s; q in rad/s",
            },
            "state": _state_dict(s),
            "file": c.file,
        })
    ref = {
        "U_ref": scales.U_ref, "c_ref": scales.c_ref, "t_ref": scales.t_ref, "S_ref": scales.S_ref,
        "air_density": scales.air_density, "mass": scales.mass, "pitch_inertia": scales.pitch_inertia,
        "gravity": scales.gravity, "m_plus": scales.m_plus, "Iy_plus": scales.Iy_plus, "g_plus": scales.g_plus,
        "force_scale": scales.force, "moment_scale": scales.moment, "weight": flyer.weight,
        "units": "SI: m/s, m, s, m^2, kg/m^3, kg, kg m^2, m/s^2, N, N m",
    }
    return {
        "format": CASES_FORMAT,
        "model": {"name": flyer.name, "source": flyer.source, "reference": model_reference(model), "key": flyer.key},
        "conventions": solver_conventions(),
        "reference": ref,
        "step": step,
        "wingbeat_period": 1.0 / flyer.frequency,
        "trim": _trim_block(tr, trim_backend, backend_options),
        "kinematics": kinematics_block(flyer, samples),
        "result_file": {
            "name": "<id>.csv in this directory, one per case",
            "columns": list(RESULT_COLUMNS),
            "optional_columns": [f"{r}_pair{p}" for p in range(len(flyer.wings)) for r in ROWS],
            "units": {"t": "s", "X": "N", "Z": "N", "M": "N m"},
            "content": "comma-separated, one header line, then one line per time step (t strictly "
                       "increasing); lines starting with # are comments; at least two whole wingbeats "
                       "[k T, (k+1) T], several recommended; per-pair columns, when given, for every pair",
        },
        "cases": cases,
    }


# -- writing result files from a flapstab backend ---------------------------------------------------------

def result_csv(t: np.ndarray, loads: np.ndarray, pairs: np.ndarray | None = None, comment: str = "") -> str:
    """CSV text of a result file.

    Parameters
    ----------
    t : ndarray (T,)
        Time [s].
    loads : ndarray (T, 3)
        X, Z [N], M [N m].
    pairs : ndarray (P, T, 3), optional
        The same per wing pair (columns ``X_pair<i>, Z_pair<i>, M_pair<i>``).
    """
    cols = [np.asarray(t)[:, None], np.asarray(loads)]
    names = list(RESULT_COLUMNS)
    if pairs is not None:
        for p in range(pairs.shape[0]):
            cols.append(pairs[p])
            names += [f"{r}_pair{p}" for r in ROWS]
    data = np.hstack(cols)
    import io

    buf = io.StringIO()
    if comment:
        for line in comment.splitlines():
            buf.write(f"# {line}\n")
    buf.write(",".join(names) + "\n")
    np.savetxt(buf, data, fmt="%.17g", delimiter=",")  # 17 digits: the floats round-trip exactly
    return buf.getvalue()


def repeated_history(h: WingbeatHistory, period: float, cycles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One backend wingbeat repeated over ``cycles`` wingbeats, with the closing sample appended.

    The backend samples one period (``t`` from ``t0`` to ``t0 + T (1 - 1/n)``); appending the
    periodic endpoint makes the trapezoid over each whole wingbeat equal to the sample mean, i.e. to the
    backend's own cycle average.

    Returns
    -------
    t : ndarray (cycles n + 1,) [s]
    loads : ndarray (cycles n + 1, 3), X, Z [N], M [N m], sum over pairs
    pairs : ndarray (P, cycles n + 1, 3)
    """
    t1 = np.asarray(h.t, dtype=float)
    per_pair = np.stack([h.force[..., 0], h.force[..., 2], h.moment[..., 1]], axis=-1)  # (P,T,3)
    if len(t1) > 1 and abs(t1[-1] - t1[0] - period) <= TIME_TOLERANCE * period:
        t1, per_pair = t1[:-1], per_pair[:, :-1]  # the backend included the endpoint: drop the duplicate
    t = (t1[None, :] + period * np.arange(cycles)[:, None]).ravel()
    t = np.append(t, t1[0] + cycles * period)
    pairs = np.concatenate([np.tile(per_pair, (1, cycles, 1)), per_pair[:, :1]], axis=1)
    return t, pairs.sum(0), pairs


def fill_case_files(doc: dict, flyer: Flyer, backend, cycles: int = DEFAULT_FILL_CYCLES,
                    per_pair: bool = True) -> dict[str, str]:
    """Result files from a flapstab backend's ``histories`` for every case of ``doc``.

    Returns
    -------
    dict of str -> str
        File name (relative to the cases directory) to CSV text.
    """
    if cycles < 2:
        raise ValueError(f"cycles must be at least 2 (the convergence check compares two wingbeats); got {cycles}")
    period = 1.0 / flyer.frequency
    out = {}
    for case in doc["cases"]:
        s = case["state"]
        state = FlightState(s["u"], s["w"], s["q"], s["v"], s["p"], s["r"], tuple(s["freestream"]))
        h = backend.histories(flyer, state)
        t, loads, pairs = repeated_history(h, period, cycles)
        comment = (f"flapstab case {case['id']}: {_state_text(state)}; filled from backend "
                   f"{getattr(backend, 'name', '?')!r}, {cycles} wingbeats")
        out[case["file"]] = result_csv(t, loads, pairs if per_pair else None, comment)
    return out


# -- reading cases.json ---------------------------------------------------------------------------------

@dataclass(frozen=True)
class CasesDocument:
    """A validated ``cases.json``.

    Attributes
    ----------
    directory, path : Path
    data : dict
        The raw document.
    reference : ReferenceScales
    step : float
    period : float
        Wingbeat period [s].
    cases : tuple of Case
        In the order of :func:`perturbation_states`.
    pair_names : tuple of str
    angle_t : ndarray
        Sample times of the recorded angles [s].
    angles : dict of str -> ndarray (P, n)
        Recorded angles [rad].
    """

    directory: Path
    path: Path
    data: dict
    reference: ReferenceScales
    step: float
    period: float
    cases: tuple
    pair_names: tuple
    angle_t: np.ndarray
    angles: dict

    @property
    def n_pairs(self) -> int:
        return len(self.pair_names)

    def case(self, case_id: str) -> Case:
        for c in self.cases:
            if c.id == case_id:
                return c
        raise ResultFileError(f"case id {case_id!r} is not in {self.path} (cases: "
                              + ", ".join(c.id for c in self.cases) + ")", file=self.directory / f"{case_id}.csv")

    def result_path(self, case: Case) -> Path:
        return self.directory / case.file

    def match(self, state: FlightState) -> Case | None:
        """The case whose state equals ``state`` within :data:`STATE_TOLERANCE`, or None."""
        for c in self.cases:
            if same_state(state, c.state, self.reference):
                return c
        return None

    def kinematics_mismatch(self, flyer: Flyer) -> str | None:
        """Why ``flyer`` is not the flyer the cases were written for, or None when it is."""
        kin = self.data["kinematics"]
        if len(flyer.wings) != self.n_pairs:
            return f"the flyer has {len(flyer.wings)} wing pairs, the cases {self.n_pairs}"
        if abs(flyer.frequency - kin["frequency"]) > KINEMATICS_TOLERANCE * kin["frequency"]:
            return f"wingbeat frequency {flyer.frequency:.9g} Hz, the cases {kin['frequency']:.9g} Hz"
        for p, (wing, rec) in enumerate(zip(flyer.wings, kin["pairs"])):
            scale = max(wing.length, 1e-30)
            if abs(wing.length - rec["length"]) > KINEMATICS_TOLERANCE * scale or np.max(
                    np.abs(np.asarray(wing.root) - np.asarray(rec["root"]))) > KINEMATICS_TOLERANCE * scale:
                return f"pair {p} ({wing.name}): length or root differ from the cases"
        angles = angles_at(flyer, self.angle_t)
        for k in ANGLES:
            diff = np.abs(angles[k] - self.angles[k])
            if np.max(diff) > KINEMATICS_TOLERANCE:
                p = int(np.argmax(np.max(diff, axis=1)))
                return f"pair {p} {k} angle differs by up to {math.degrees(np.max(diff)):.3g} deg"
        return None


def same_state(a: FlightState, b: FlightState, scales: ReferenceScales) -> bool:
    """Whether two states agree within :data:`STATE_TOLERANCE` of ``U_ref`` and ``1/t_ref``."""
    def vec(s):
        return (np.r_[s.u, s.w, s.v, np.asarray(s.freestream, float)] / scales.U_ref,
                np.r_[s.q, s.p, s.r] * scales.t_ref)

    (va, ra), (vb, rb) = vec(a), vec(b)
    return bool(np.all(np.abs(va - vb) <= STATE_TOLERANCE) and np.all(np.abs(ra - rb) <= STATE_TOLERANCE))


#: the recorded derived scales (m+, I_y+, g+, force and moment scales, weight) must agree with those
#: computed from the recorded SI values within this fraction: far above JSON round-off, far below an edit
DERIVED_TOLERANCE = 1e-9


def _check_scales(scales: ReferenceScales, ref: dict, path: Path) -> None:
    """The derived scales of ``scales`` are finite and positive and agree with those recorded in ``ref``
    (a hand edit of one SI value leaves them inconsistent; extreme values overflow them)."""
    derived = {"m_plus": "m_plus", "Iy_plus": "Iy_plus", "g_plus": "g_plus", "force_scale": "force",
               "moment_scale": "moment"}
    values = {}
    for key, attr in derived.items():
        try:
            values[key] = float(getattr(scales, attr))
        except (ZeroDivisionError, OverflowError):
            values[key] = math.nan
        if not (math.isfinite(values[key]) and values[key] > 0):
            raise ResultFileError(f"the SI values give {key} = {plain(values[key])}; expected a finite positive "
                                  "derived scale (are the values of [reference] in SI units?)", file=path,
                                  key="reference")
    try:
        values["weight"] = scales.mass * scales.gravity
    except OverflowError:  # pragma: no cover - float multiplication gives inf, not an error
        values["weight"] = math.inf
    for key, v in values.items():
        rec = ref.get(key)
        if rec is None:
            continue
        if not _finite(rec) or abs(float(rec) - v) > DERIVED_TOLERANCE * abs(v):
            raise ResultFileError(f"got {plain(rec)}; the recorded SI values give {v:.10g} (the [reference] values "
                                  "disagree: was one of them edited?)", file=path, key=f"reference.{key}")


class _LongInteger(ValueError):
    """An integer literal of more than :data:`_MAX_INT_DIGITS` digits in cases.json."""


def _parse_int(text: str) -> int:
    digits = len(text.lstrip("-"))
    if digits > _MAX_INT_DIGITS:
        raise _LongInteger(digits)
    return int(text)


def _require(d, key, kind, path: Path, where: str):
    if not isinstance(d, dict) or key not in d:
        raise ResultFileError(f"missing key; expected the {CASES_FORMAT} document written by 'flapstab cases'",
                              file=path, key=f"{where}{key}")
    v = d[key]
    if kind is float:
        ok = _finite(v)
        what = "a finite number"
    elif kind is int:
        ok = isinstance(v, int) and not isinstance(v, bool)
        what = "an integer"
    else:
        ok = isinstance(v, kind)
        what = {dict: "an object", list: "a list", str: "a string"}.get(kind, str(kind))
    if not ok:
        raise ResultFileError(f"got {plain(v)}; expected {what}", file=path, key=f"{where}{key}")
    return v


def _finite(v) -> bool:
    from models.loader import is_number

    return is_number(v)


def read_cases(directory: str | Path) -> CasesDocument:
    """Read and validate ``directory/cases.json``.

    Raises
    ------
    ResultFileError
        Missing file, JSON syntax error (with its line), wrong format, missing or ill-typed keys, or
        cases that are not the 13 states of the recorded reference and step.
    """
    from models.loader import check_tree

    directory = Path(directory)
    path = directory / CASES_FILE
    try:
        text = read_directory_file(path, directory, MAX_CASES_BYTES, "cases.json document", encoding="utf-8-sig")
    except FileNotFoundError:
        raise ResultFileError("no such file; write it with 'flapstab cases MODEL --out DIR'", file=path) from None
    except OSError as exc:
        raise ResultFileError(f"cannot read: {exc.strerror or exc}", file=path) from None
    try:
        data = json.loads(text, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise ResultFileError(f"invalid JSON: {exc.msg} (column {exc.colno})", file=path, line=exc.lineno) from None
    except _LongInteger as exc:
        m = re.search(r"(?<![\d.eE+-])-?\d{%d,}" % (_MAX_INT_DIGITS + 1), text)
        line = text.count("\n", 0, m.start()) + 1 if m else None
        raise ResultFileError(f"an integer of {exc.args[0]} digits; expected numbers within the float range "
                              f"(integers of at most {_MAX_INT_DIGITS} digits)", file=path, line=line) from None
    except RecursionError:
        raise ResultFileError("objects or arrays nested too deeply to parse; expected the flapstab-cases/1 "
                              "document written by 'flapstab cases'", file=path) from None
    if not isinstance(data, dict):
        raise ResultFileError(f"expected a JSON object of format {CASES_FORMAT}", file=path)
    try:
        check_tree(data, str(path), language="JSON")
    except ModelFileError as exc:
        raise ResultFileError(exc.detail, file=path, key=exc.key, problems=exc.problems) from None
    fmt = data.get("format")
    if fmt != CASES_FORMAT:
        raise ResultFileError(f"got {plain(fmt)}; expected {CASES_FORMAT!r}", file=path, key="format")
    model = _require(data, "model", dict, path, "")
    ref_name = model.get("reference")
    if ref_name is not None and not isinstance(ref_name, str):
        raise ResultFileError(f"got {plain(ref_name)}; expected a built-in model name or the name of the model "
                              f"file in the cases directory ({MODEL_FILE!r})", file=path, key="model.reference")
    ref = _require(data, "reference", dict, path, "")
    vals = {k: _require(ref, k, float, path, "reference.") for k in
            ("U_ref", "c_ref", "t_ref", "S_ref", "air_density", "mass", "pitch_inertia", "gravity")}
    for k, v in vals.items():
        if v <= 0:
            raise ResultFileError(f"got {plain(v)}; expected a positive number (SI)", file=path, key=f"reference.{k}")
    scales = ReferenceScales(**vals)
    _check_scales(scales, ref, path)
    step = _require(data, "step", float, path, "")
    if not (0 < step < 1):
        raise ResultFileError(f"got {plain(step)}; expected a nondimensional step in (0, 1)", file=path, key="step")
    period = _require(data, "wingbeat_period", float, path, "")
    if abs(period - scales.t_ref) > 1e-12 * scales.t_ref:
        raise ResultFileError(f"got {plain(period)} s; expected the reference time t_ref = {plain(scales.t_ref)} s",
                              file=path, key="wingbeat_period")
    _require(data, "trim", dict, path, "")
    kin = _require(data, "kinematics", dict, path, "")
    _require(kin, "frequency", float, path, "kinematics.")
    t_raw = _require(kin, "t", list, path, "kinematics.")
    if len(t_raw) > MAX_ANGLE_SAMPLES:
        raise ResultFileError(f"has {len(t_raw)} sample times; at most {MAX_ANGLE_SAMPLES} accepted "
                              f"(flapstab writes {ANGLE_SAMPLES})", file=path, key="kinematics.t")
    t = _float_array(t_raw)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ResultFileError("expected increasing finite sample times [s]", file=path, key="kinematics.t")
    pairs = _require(kin, "pairs", list, path, "kinematics.")
    if not pairs:
        raise ResultFileError("expected at least one wing pair", file=path, key="kinematics.pairs")
    if len(pairs) > MAX_PAIRS:
        raise ResultFileError(f"has {len(pairs)} wing pairs; at most {MAX_PAIRS} accepted", file=path,
                              key="kinematics.pairs")
    angles = {k: [] for k in ANGLES}
    names = []
    for p, rec in enumerate(pairs):
        where = f"kinematics.pairs[{p}]."
        names.append(str(rec.get("name", f"pair {p}")) if isinstance(rec, dict) else "")
        _require(rec, "length", float, path, where)
        root = _require(rec, "root", list, path, where)
        if len(root) != 3 or not all(_finite(x) for x in root):
            raise ResultFileError(f"got {plain(root)}; expected three numbers [m]", file=path, key=where + "root")
        for k in ANGLES:
            arr = _float_array(_require(rec, k, list, path, where))
            if arr.shape != (len(t),) or not np.all(np.isfinite(arr)):
                raise ResultFileError(f"expected {len(t)} finite angles [deg], one per sample time",
                                      file=path, key=where + k)
            angles[k].append(np.radians(arr))
    raw_cases = _require(data, "cases", list, path, "")
    if len(raw_cases) > MAX_CASES:
        raise ResultFileError(f"has {len(raw_cases)} cases; at most {MAX_CASES} accepted (a step study needs 13)",
                              file=path, key="cases")
    expected = make_cases(scales, step)
    by_id = {}
    for i, rec in enumerate(raw_cases):
        where = f"cases[{i}]."
        cid = _require(rec, "id", str, path, where)
        if cid in by_id:
            raise ResultFileError(f"duplicate case id {plain(cid)}", file=path, key=where + "id")
        fname = _require(rec, "file", str, path, where)
        if Path(fname).name != fname or not fname.endswith(".csv") or fname.startswith("."):
            raise ResultFileError(f"got {plain(fname)}; expected a .csv file name inside the cases directory",
                                  file=path, key=where + "file")
        st = _require(rec, "state", dict, path, where)
        comps = [_require(st, k, float, path, where + "state.") for k in ("u", "w", "q", "v", "p", "r")]
        fs = _require(st, "freestream", list, path, where + "state.")
        if len(fs) != 3 or not all(_finite(x) for x in fs):
            raise ResultFileError(f"got {plain(fs)}; expected three finite numbers [m/s]", file=path,
                                  key=where + "state.freestream")
        by_id[cid] = (rec, FlightState(*comps, tuple(float(x) for x in fs)), fname)
    cases = []
    for exp in expected:
        if exp.id not in by_id:
            raise ResultFileError(f"no case {exp.id!r} ({_state_text(exp.state)}); the derivatives with step "
                                  f"{step} need {', '.join(c.id for c in expected)}", file=path, key="cases")
        rec, state, fname = by_id.pop(exp.id)
        if not same_state(state, exp.state, scales):
            raise ResultFileError(f"case {exp.id!r} has state {_state_text(state)}; the recorded reference "
                                  f"and step give {_state_text(exp.state)}", file=path, key="cases")
        cases.append(Case(exp.id, exp.role, exp.variable, exp.sign, exp.step, state, fname))
    if by_id:
        raise ResultFileError(f"unexpected case id(s) {sorted(by_id)}; expected {[c.id for c in expected]}",
                              file=path, key="cases")
    files = [c.file for c in cases]
    if len(set(files)) != len(files):
        raise ResultFileError("two cases share a result file", file=path, key="cases")
    return CasesDocument(directory, path, data, scales, step, period, tuple(cases), tuple(names), t,
                         {k: np.array(v) for k, v in angles.items()})


def _float_array(values: list) -> np.ndarray:
    """``values`` as a float array, or ``[nan]`` (rejected by the caller's finiteness check) when they
    are not all finite numbers."""
    if not all(_finite(x) for x in values):
        return np.array([np.nan])
    return np.asarray(values, dtype=float)


# -- reading and averaging result files -----------------------------------------------------------------

@dataclass(frozen=True)
class ResultHistory:
    """A validated result file.

    Attributes
    ----------
    file : Path
    t : ndarray (T,) [s]
    loads : ndarray (T, 3)
        X, Z [N], M [N m].
    pairs : ndarray (P, T, 3) or None
        Per-pair columns, when the file has them.
    """

    file: Path
    t: np.ndarray
    loads: np.ndarray
    pairs: np.ndarray | None


def _columns(names: list[str], path: Path, line: int, n_pairs: int) -> tuple[list[int], list[list[int]] | None]:
    expected_msg = (f"expected the columns {', '.join(RESULT_COLUMNS)} (t in s, X and Z in N, M in N m), "
                    f"optionally with X_pair<i>, Z_pair<i>, M_pair<i> for every pair i = 0..{n_pairs - 1}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ResultFileError(f"duplicate column(s) {plain(dup)}; {expected_msg}", file=path, line=line)
    missing = [c for c in RESULT_COLUMNS if c not in names]
    extra = [n for n in names if n not in RESULT_COLUMNS and not PAIR_COLUMN.match(n)]
    if missing or extra:
        what = (f"missing {missing}" if missing else "") + ("; " if missing and extra else "") + (
            f"unknown {plain(extra)}" if extra else "")
        raise ResultFileError(f"wrong column set ({what}); {expected_msg}", file=path, line=line)
    main = [names.index(c) for c in RESULT_COLUMNS]
    pair_names = [n for n in names if PAIR_COLUMN.match(n)]
    if not pair_names:
        return main, None
    want = [f"{r}_pair{p}" for p in range(n_pairs) for r in ROWS]
    if sorted(pair_names) != sorted(want):
        raise ResultFileError(f"wrong per-pair columns {plain(pair_names)}; expected all of {want} or none", file=path,
                              line=line)
    return main, [[names.index(f"{r}_pair{p}") for r in ROWS] for p in range(n_pairs)]


def read_result_file(path: str | Path, n_pairs: int = 1, directory: str | Path | None = None) -> ResultHistory:
    """Read and validate a result CSV.

    Parameters
    ----------
    path : str or Path
        The result file.
    n_pairs : int
        Wing pairs of the flyer (for the optional per-pair columns).
    directory : str or Path, optional
        The cases directory (default: the file's own directory): a link leading out of it is not
        followed.

    Raises
    ------
    ResultFileError
        Missing or unreadable file, a link out of the directory, not a regular file, more than
        :data:`MAX_RESULT_BYTES` bytes or :data:`MAX_RESULT_ROWS` rows, no header, wrong column set (line
        of the header), a row with the wrong number of fields, a non-numeric or non-finite value, or a
        time that does not increase (each with its line).
    """
    path = Path(path)
    try:
        text = read_directory_file(path, Path(directory) if directory is not None else path.parent,
                                   MAX_RESULT_BYTES, "result file", encoding="utf-8-sig")
    except FileNotFoundError:
        raise ResultFileError("no such file; the external solver must write it (docs/external-solvers.md)",
                              file=path) from None
    except OSError as exc:
        raise ResultFileError(f"cannot read: {exc.strerror or exc}", file=path) from None
    lines = text.splitlines()
    content = [i for i, s in enumerate(lines) if s.strip() and not s.lstrip().startswith("#")]
    if not content:
        raise ResultFileError("empty file; expected a header line and data rows", file=path)
    header = content[0]
    names = [c.strip() for c in lines[header].split(",")]
    if len(names) > len(RESULT_COLUMNS) + 3 * n_pairs:
        raise ResultFileError(f"{len(names)} columns in the header; expected at most {len(RESULT_COLUMNS) + 3 * n_pairs} "
                              f"({', '.join(RESULT_COLUMNS)} and X_pair<i>, Z_pair<i>, M_pair<i> for i = 0..{n_pairs - 1})",
                              file=path, line=header + 1)
    main, pair_idx = _columns(names, path, header + 1, n_pairs)
    rows = content[1:]
    if not rows:
        raise ResultFileError("no data rows after the header", file=path)
    if len(rows) > MAX_RESULT_ROWS:
        raise ResultFileError(f"{len(rows)} data rows; at most {MAX_RESULT_ROWS} accepted (resample the history or "
                              "drop its early wingbeats)", file=path)
    fields_ = [lines[i].split(",") for i in rows]
    lengths = np.fromiter((len(f) for f in fields_), dtype=int, count=len(fields_))
    bad = np.flatnonzero(lengths != len(names))
    if bad.size:
        i = bad[0]
        raise ResultFileError(f"{lengths[i]} fields; expected {len(names)} ({', '.join(names)})", file=path,
                              line=rows[i] + 1)
    try:
        data = np.array(fields_, dtype=float)
    except ValueError:
        for i, f in enumerate(fields_):  # locate the offending value (error path only)
            for name, v in zip(names, f):
                try:
                    float(v)
                except ValueError:
                    raise ResultFileError(f"non-numeric value {plain(v.strip())} in column {name}", file=path,
                                          line=rows[i] + 1) from None
        raise  # pragma: no cover - numpy and float() disagree
    finite = np.isfinite(data)
    if not finite.all():
        i, j = np.argwhere(~finite)[0]
        raise ResultFileError(f"non-finite value {plain(lines[rows[i]].split(',')[j].strip())} in column {names[j]}",
                              file=path, line=rows[i] + 1)
    t = data[:, main[0]]
    dt = np.diff(t)
    nonincr = np.flatnonzero(dt <= 0)
    if nonincr.size:
        i = nonincr[0] + 1
        raise ResultFileError(f"time t = {plain(t[i])} s does not increase (previous row t = {plain(t[i - 1])} s); "
                              "expected strictly increasing times", file=path, line=rows[i] + 1)
    loads = data[:, main[1:]]
    pairs = None if pair_idx is None else np.stack([data[:, idx] for idx in pair_idx])
    return ResultHistory(path, t, loads, pairs)


def _antiderivative(t: np.ndarray, y: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Integral of the piecewise-linear interpolant of ``y(t)`` from ``t[0]`` to each ``x``.

    ``y`` is (T, k); returns (len(x), k). At sample times this is the cumulative trapezoid rule, so a
    whole-wingbeat window whose edges are samples integrates exactly as ``np.trapezoid`` does.
    """
    dt = np.diff(t)
    cum = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(0.5 * (y[1:] + y[:-1]) * dt[:, None], axis=0)])
    x = np.clip(x, t[0], t[-1])
    j = np.clip(np.searchsorted(t, x, side="right") - 1, 0, len(t) - 2)
    frac = ((x - t[j]) / dt[j])[:, None]
    yx = y[j] + (y[j + 1] - y[j]) * frac
    return cum[j] + 0.5 * (y[j] + yx) * (x - t[j])[:, None]


@dataclass(frozen=True)
class CaseResult:
    """Cycle analysis of one result file.

    Attributes
    ----------
    case : Case
    file : Path
    wingbeats : int
        Whole wingbeats ``[k T, (k+1) T]`` the file covers.
    first_wingbeat : int
        ``k`` of the first of them.
    cycles : int
        Wingbeats averaged (the last ones).
    cycle_means : ndarray (wingbeats, 3)
        Mean X, Z [N], M [N m] of each whole wingbeat (trapezoid rule).
    mean : ndarray (3,)
        Mean over the last ``cycles`` wingbeats.
    pair_means : ndarray (P, 3) or None
    change : ndarray (3,)
        ``|mean(last) - mean(previous)|`` over ``m g`` (X, Z) and ``m g c`` (M) [-].
    change_absolute : ndarray (3,)
        The same in N, N, N m.
    periodicity : ndarray (3,)
        RMS over the last wingbeat of ``y(t) - y(t - T)``, on the same scales [-] (reported, not checked).
    samples : int
    """

    case: Case
    file: Path
    wingbeats: int
    first_wingbeat: int
    cycles: int
    cycle_means: np.ndarray
    mean: np.ndarray
    pair_means: np.ndarray | None
    change: np.ndarray
    change_absolute: np.ndarray
    periodicity: np.ndarray
    samples: int


def _load_scales(ref: ReferenceScales) -> np.ndarray:
    W = ref.mass * ref.gravity
    return np.array([W, W, W * ref.c_ref])


def analyze_case(history: ResultHistory, case: Case, reference: ReferenceScales, *, cycles: int = DEFAULT_CYCLES,
                 tolerance: float = DEFAULT_TOLERANCE) -> CaseResult:
    """Whole-wingbeat means, the convergence check and the average of the last ``cycles`` wingbeats.

    Raises
    ------
    ResultFileError
        Fewer than two whole wingbeats, or fewer than ``cycles``.
    NotConvergedError
        The mean of the last wingbeat differs from the one before by more than ``tolerance`` of the
        weight (X, Z) or of ``m g c`` (M).
    """
    if cycles < 1:
        raise ValueError(f"cycles must be at least 1; got {cycles}")
    T = reference.t_ref
    t = history.t
    path = history.file
    k0 = math.ceil(t[0] / T - TIME_TOLERANCE)
    k1 = math.floor(t[-1] / T + TIME_TOLERANCE)
    n = k1 - k0
    span = f"t = {t[0]:.6g} .. {t[-1]:.6g} s ({(t[-1] - t[0]) / T:.3g} wingbeats of T = {T:.6g} s)"
    if n < 2:
        raise ResultFileError(f"too short: {span} holds {max(n, 0)} whole wingbeat(s) [k T, (k+1) T]; "
                              "the convergence check needs at least two", file=path)
    if cycles > n:
        raise ResultFileError(f"{span} holds {n} whole wingbeats; cannot average the last {cycles}", file=path)
    edges = T * np.arange(k0, k1 + 1)
    ys = history.loads if history.pairs is None else np.concatenate(
        [history.loads, np.concatenate(list(history.pairs), axis=1)], axis=1)
    F = _antiderivative(t, ys, edges)
    means_all = np.diff(F, axis=0) / T  # (n, 3 + 3P)
    avg_all = (F[-1] - F[-1 - cycles]) / (cycles * T)
    means = means_all[:, :3]
    scale = _load_scales(reference)
    change_abs = np.abs(means[-1] - means[-2])
    change = change_abs / scale
    # periodicity: the last wingbeat against the one before, sample by sample
    last = (t >= edges[-2] - TIME_TOLERANCE * T) & (t <= edges[-1] + TIME_TOLERANCE * T)
    prev = np.stack([np.interp(t[last] - T, t, history.loads[:, k]) for k in range(3)], axis=1)
    periodicity = np.sqrt(np.mean((history.loads[last] - prev) ** 2, axis=0)) / scale
    worst = int(np.argmax(change / tolerance))
    if change[worst] > tolerance:
        name = ROWS[worst]
        unit, sc = ("N m", "m g c") if name == "M" else ("N", "m g")
        raise NotConvergedError(
            f"not converged: the mean {name} of the last wingbeat ({means[-1, worst]:.6g} {unit}, t = "
            f"{edges[-2]:.6g} .. {edges[-1]:.6g} s) differs from the wingbeat before ({means[-2, worst]:.6g} "
            f"{unit}) by {change[worst]:.3%} of {sc}, above the tolerance {tolerance:.3%}; run more "
            "wingbeats or set --tolerance", file=path)
    pair_means = None if history.pairs is None else avg_all[3:].reshape(-1, 3)
    return CaseResult(case, path, n, k0, cycles, means, avg_all[:3], pair_means, change, change_abs,
                      periodicity, len(t))


# -- the backend ------------------------------------------------------------------------------------------

class ExternalBackend(BaseBackend):
    """The results of an external solver as a backend: cycle-average loads of the cases in a directory.

    Parameters
    ----------
    directory : str or Path
        The cases directory (``cases.json`` and the result files).
    cycles : int
        Wingbeats averaged, the last ones of each file.
    tolerance : float
        Convergence tolerance of :func:`analyze_case` [-].
    check_kinematics : bool
        Refuse a flyer whose kinematics differ from those the cases were written for (the results hold
        only for them). A ``None`` flyer skips the check.

    Notes
    -----
    The files give X, Z and M; the lateral loads Y, L, N are zero (the flyer is left-right symmetric
    and the cases perturb only u, w, q). Per-pair loads are NaN when the files have no per-pair columns.
    Only the 13 recorded states can be evaluated: a trim (which moves the kinematics) cannot use this
    backend; :func:`derivatives.estimate_derivatives` with the trimmed flyer and the recorded step can.
    """

    name = "external"

    def __init__(self, directory: str | Path, *, cycles: int = DEFAULT_CYCLES, tolerance: float = DEFAULT_TOLERANCE,
                 check_kinematics: bool = True):
        super().__init__()
        if cycles < 1:
            raise ValueError(f"cycles must be at least 1; got {cycles}")
        if not tolerance > 0:
            raise ValueError(f"tolerance must be positive; got {tolerance}")
        self.cases = read_cases(directory)
        self.cycles, self.tolerance, self.check_kinematics = int(cycles), float(tolerance), check_kinematics
        self._results: dict[str, CaseResult] = {}
        self._histories_cache: dict[str, ResultHistory] = {}

    def options(self) -> dict:
        """Constructor options, for reports."""
        return {"cases": str(self.cases.directory), "cycles": self.cycles, "tolerance": self.tolerance}

    def history(self, case: Case) -> ResultHistory:
        """The validated result file of ``case`` (read once)."""
        if case.id not in self._histories_cache:
            self._histories_cache[case.id] = read_result_file(self.cases.result_path(case), self.cases.n_pairs,
                                                              self.cases.directory)
        return self._histories_cache[case.id]

    def result(self, case: Case | str) -> CaseResult:
        """Cycle analysis of a case (by object or id), cached."""
        if isinstance(case, str):
            case = self.cases.case(case)
        if case.id not in self._results:
            self._results[case.id] = analyze_case(self.history(case), case, self.cases.reference,
                                                  cycles=self.cycles, tolerance=self.tolerance)
        return self._results[case.id]

    def _case_for(self, state: FlightState) -> Case:
        c = self.cases.match(state)
        if c is None:
            raise BackendError(f"external backend: no case in {self.cases.path} for the state "
                               f"{_state_text(state)}; the cases are "
                               + "; ".join(f"{k.id} ({_state_text(k.state)})" for k in self.cases.cases))
        return c

    def _check(self, flyer: Flyer | None) -> None:
        if flyer is None or not self.check_kinematics:
            return
        why = self.cases.kinematics_mismatch(flyer)
        if why:
            raise BackendError(f"external backend: flyer {plain(flyer.name)} is not the trimmed flyer the cases in "
                               f"{self.cases.path} were written for ({why}); the results hold only for it")

    def _evaluate(self, flyer: Flyer | None, states: Sequence[FlightState]) -> CycleLoads:
        self._check(flyer)
        res = [self.result(self._case_for(s)) for s in states]
        B, P = len(res), self.cases.n_pairs
        mean = np.array([r.mean for r in res])  # (B, 3): X, Z, M
        force = np.zeros((B, 3))
        moment = np.zeros((B, 3))
        force[:, 0], force[:, 2], moment[:, 1] = mean[:, 0], mean[:, 1], mean[:, 2]
        bpf = np.full((B, P, 3), np.nan)
        bpm = np.full((B, P, 3), np.nan)
        for b, r in enumerate(res):
            if r.pair_means is not None:
                bpf[b, :, 1] = bpm[b, :, 0] = bpm[b, :, 2] = 0.0
                bpf[b, :, 0], bpf[b, :, 2], bpm[b, :, 1] = r.pair_means.T
        return CycleLoads(force, moment, bpf, bpm)

    def _histories(self, flyer: Flyer | None, state: FlightState = HOVER) -> WingbeatHistory:
        """The last whole wingbeat of the matching case, per pair (needs the per-pair columns).

        The angles are those of ``flyer`` at the file's times, or without a flyer the recorded ones
        interpolated linearly (360 samples per wingbeat); ``aoa_075`` (which depends on the solver's
        flow) is NaN.
        """
        self._check(flyer)
        case = self._case_for(state)
        h = self.history(case)
        r = self.result(case)
        if h.pairs is None:
            raise BackendError(f"external backend: {h.file} has no per-pair columns; time histories per pair "
                               "need X_pair<i>, Z_pair<i>, M_pair<i>")
        T = self.cases.period
        a = T * (r.first_wingbeat + r.wingbeats - 1)
        sel = (h.t >= a - TIME_TOLERANCE * T) & (h.t < a + T * (1 - TIME_TOLERANCE))
        t = h.t[sel] - a
        pp = h.pairs[:, sel]
        zeros = np.zeros_like(pp[..., 0])
        force = np.stack([pp[..., 0], zeros, pp[..., 1]], axis=-1)
        moment = np.stack([zeros, pp[..., 2], zeros], axis=-1)
        if flyer is not None:
            angles = angles_at(flyer, t)
        else:
            at = self.cases.angle_t
            angles = {k: np.array([np.interp(t, at, v, period=T) for v in self.cases.angles[k]]) for k in ANGLES}
        angles["aoa_075"] = np.full_like(angles["pitch"], np.nan)
        return WingbeatHistory(t, force, moment, angles, self.cases.pair_names)


# -- ingest ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class IngestResult:
    """Derivatives from an external solver's results.

    Attributes
    ----------
    cases : CasesDocument
    results : tuple of CaseResult
        In case order.
    loads : ndarray (13, 3)
        Averaged X, Z [N], M [N m] of the cases.
    derivatives : Derivatives
        With the step study; no control derivatives (the cases do not move the kinematics).
    reference : ReferenceScales
    trim : TrimResult or None
        The trim rebuilt from ``cases.json`` and the model file (None when the model is unavailable or no
        longer gives the recorded kinematics): controls and effectiveness of the trim backend, residual
        and loads of the external solver at the base case.
    flyer : Flyer or None
        The trimmed flyer, when rebuilt.
    base_residual : dict
        ``X``, ``Z + m g`` [N] and ``M`` [N m] of the external solver at the base case.
    convergence_bound : dict
        Per derivative (nondimensional): ``(|dX+| + |dX-|)/(2 h)`` from the last cycle-to-cycle changes of
        its two full-step cases, an indication of how far the still-moving means can shift it.
    notes : tuple of str
    cycles : int
    tolerance : float
    wall_s : float
    """

    cases: CasesDocument
    results: tuple
    loads: np.ndarray
    derivatives: Derivatives
    reference: ReferenceScales
    trim: TrimResult | None
    flyer: Flyer | None
    base_residual: dict
    convergence_bound: dict
    notes: tuple
    cycles: int
    tolerance: float
    wall_s: float = 0.0


def stray_result_files(cases: CasesDocument) -> list[Path]:
    """CSV files in the cases directory that belong to no case."""
    known = {c.file for c in cases.cases}
    return sorted(p for p in cases.directory.glob("*.csv") if p.name not in known)


def rebuild_trim(cases: CasesDocument, base_loads: np.ndarray) -> tuple[TrimResult | None, str]:
    """The trimmed flyer and its TrimResult from the recorded model and control offsets, with a note.

    The flyer is accepted only when it gives the recorded kinematics and reference scales; otherwise
    ``(None, reason)``.
    """
    from models.loader import load_model

    data = cases.data
    ref_name = data["model"].get("reference")
    tr_rec = data["trim"]
    try:
        controls = tuple(tr_rec["controls"])
        conv = [(1.0 if c == "frequency" else math.pi / 180.0) for c in controls]
        values = np.array([tr_rec["values"][c] * f for c, f in zip(controls, conv)], dtype=float)
        offsets = np.array([tr_rec["offsets"][c] * f for c, f in zip(controls, conv)], dtype=float)
        eff = np.array([[tr_rec["effectiveness"][c][r] / f for c, f in zip(controls, conv)] for r in ROWS], dtype=float)
        iterations = tr_rec.get("iterations", 0)
        if not (isinstance(iterations, int) and not isinstance(iterations, bool) and 0 <= iterations <= 10**9):
            raise ValueError(f"iterations = {plain(iterations)}, expected a count")
        if not all(np.all(np.isfinite(a)) for a in (values, offsets, eff)):
            raise ValueError("non-finite control values, offsets or effectiveness")
    except (KeyError, TypeError, ValueError, OverflowError) as exc:
        return None, f"the trim record of {cases.path} is incomplete ({type(exc).__name__} {plain(str(exc))}); trim not shown"
    if not ref_name:
        return None, f"{cases.path} names no model; trim not shown"
    from models.loader import builtin_path

    if "/" not in ref_name and not ref_name.endswith(".toml") and builtin_path(ref_name) is not None:
        target = ref_name
    else:
        # a file is read only from inside the cases directory ('flapstab cases' copies it there): a
        # cases.json from elsewhere must not make ingest read, or quote, files outside it
        target = _inside(cases.directory / ref_name, cases.directory)
        if target is None:
            return None, (f"model {plain(ref_name)} is outside the cases directory {cases.directory} and was not "
                          f"read (copy the model file into the directory as {MODEL_FILE!r} and name it in "
                          "model.reference); trim not shown")
    try:
        flyer = load_model(target if isinstance(target, str) else str(target)).with_controls(controls, offsets)
    except (ModelFileError, OSError, KeyError) as exc:
        return None, f"model {plain(ref_name)} could not be loaded ({exc}); trim not shown"
    why = cases.kinematics_mismatch(flyer)
    if why is None:
        rebuilt = ReferenceScales.from_flyer(flyer)
        for k in ("U_ref", "c_ref", "t_ref", "S_ref", "air_density", "mass", "pitch_inertia", "gravity"):
            a, b = getattr(rebuilt, k), getattr(cases.reference, k)
            if abs(a - b) > KINEMATICS_TOLERANCE * abs(b):
                why = f"reference {k} = {a:.9g}, the cases {b:.9g}"
                break
    if why is not None:
        return None, f"model {plain(ref_name)} no longer gives the kinematics of the cases ({why}); trim not shown"
    W = flyer.weight
    residual = {"X": float(base_loads[0]), "Z": float(base_loads[1] + W), "M": float(base_loads[2])}
    note = (f"kinematics trimmed by backend {plain(tr_rec.get('backend'))} ({tr_rec.get('iterations')} iterations); "
            "the residual shown is the external solver's at the base case")
    tr = TrimResult(flyer, controls, values, offsets, residual, np.asarray(base_loads, float), eff,
                    iterations, 0, bool(tr_rec.get("converged", True)), 0.0, note)
    return tr, note


def ingest(directory: str | Path, *, cycles: int = DEFAULT_CYCLES, tolerance: float = DEFAULT_TOLERANCE,
           rebuild: bool = True) -> IngestResult:
    """Read every result file of a cases directory and compute the derivatives.

    Parameters
    ----------
    directory : str or Path
        Directory with ``cases.json`` (``flapstab cases``) and one ``<id>.csv`` per case.
    cycles : int
        Wingbeats averaged per file (the last ones).
    tolerance : float
        Largest accepted change of the last wingbeat's mean against the one before, as a fraction of
        ``m g`` (X, Z) and ``m g c`` (M).
    rebuild : bool
        Rebuild the trimmed flyer and trim record from the model named in ``cases.json``.

    Raises
    ------
    ResultFileError
        A malformed ``cases.json``, a missing or malformed result file, a CSV in the directory that is no
        case's, or a history shorter than two wingbeats.
    NotConvergedError
        A history that has not settled within ``tolerance``.

    Warns
    -----
    StepStudyWarning
        When halving the step changes a derivative by more than 1%.
    ConvergenceWarning
        When the cycle-to-cycle change of the cases could move a derivative by more than 1%.
    """
    t0 = time.perf_counter()
    backend = ExternalBackend(directory, cycles=cycles, tolerance=tolerance, check_kinematics=False)
    cases = backend.cases
    stray = stray_result_files(cases)
    if stray:
        raise ResultFileError(f"case id {plain(stray[0].stem)} is not in {cases.path} (cases: "
                              + ", ".join(c.id for c in cases.cases) + ")", file=stray[0])
    # every file is read and checked before anything is computed, in case order
    results = tuple(backend.result(c) for c in cases.cases)
    ref = cases.reference
    states = [c.state for c in cases.cases]
    loads = backend.evaluate(None, states).longitudinal()
    step = cases.step
    D, _, change = derivatives_from_loads(loads, ref, step)
    dim, nd, study, bound = {}, {}, {}, {}
    # convergence bound: the full-step cases are results[1:7] in (u+, u-, w+, w-, q+, q-) order
    dchg = np.array([r.change_absolute for r in results[1:7]])  # (6, 3)
    Dbound = np.empty((3, 3))
    for j, col in enumerate(COLS):
        h = step * (ref.U_ref if col != "q" else 1.0 / ref.t_ref)
        Dbound[:, j] = (dchg[2 * j] + dchg[2 * j + 1]) / (2 * h)
    row_scale = np.max(np.abs(D), axis=1, keepdims=True)
    rel_bound = Dbound / np.maximum(np.abs(D), STEP_STUDY_FLOOR * np.maximum(row_scale, 1e-300))
    for i, r in enumerate(ROWS):
        for j, c in enumerate(COLS):
            k = f"{r}_{c}"
            sc = ref.derivative_scale(r, c)
            dim[k] = float(D[i, j])
            nd[k] = float(D[i, j] / sc)
            study[k] = float(change[i, j])
            bound[k] = {"nondimensional": float(Dbound[i, j] / sc), "relative": float(rel_bound[i, j])}
    bad = [k for k in NAMES if study[k] > STEP_STUDY_WARNING]
    if bad:
        warnings.warn("halving the step changed " + ", ".join(f"{k} by {study[k]:.2%}" for k in bad)
                      + f" (threshold {STEP_STUDY_WARNING:.0%}); the derivatives may not be converged in the step",
                      StepStudyWarning, stacklevel=2)
    loose = [k for k in NAMES if bound[k]["relative"] > STEP_STUDY_WARNING]
    if loose:
        warnings.warn("the cycle-to-cycle change of the case means could move " + ", ".join(
            f"{k} by {bound[k]['relative']:.2%}" for k in loose) + "; run more wingbeats or a larger step",
            ConvergenceWarning, stacklevel=2)
    der = Derivatives(nd, dim, study, step, {}, len(states), time.perf_counter() - t0)
    W = ref.mass * ref.gravity
    base = loads[0]
    base_residual = {"X": float(base[0]), "Z": float(base[1] + W), "M": float(base[2]),
                     "relative": {"X": float(base[0] / W), "Z": float((base[1] + W) / W),
                                  "M": float(base[2] / (W * ref.c_ref))}}
    notes = []
    tr = None
    if rebuild:
        tr, note = rebuild_trim(cases, base)
        notes.append(note)
    else:
        notes.append("trim not rebuilt (rebuild=False)")
    notes.append("no control derivatives: the cases perturb the body motion only, not the kinematics")
    return IngestResult(cases, results, loads, der, ref, tr, None if tr is None else tr.flyer, base_residual,
                        bound, tuple(notes), cycles, tolerance, time.perf_counter() - t0)
