"""Model files (TOML, ``format = "flapstab-model/1"``) -> :class:`~models.flyer.Flyer`.

Every rejection is a :class:`~models.errors.ModelFileError` naming the file, the key, the value and
what was expected with its unit. The format is documented in ``docs/model-format.md``.
"""

from __future__ import annotations

import math
import tomllib
from importlib import resources
from pathlib import Path

from .airfoils import airfoil_from_spec
from .errors import ModelFileError
from .flyer import DEFAULT_TRIM_CONTROLS, Body, Environment, Flyer, WingPair
from .kinematics import FourierKinematics, FourierSeries, ParametricKinematics
from .planform import Planform

MODEL_FORMAT = "flapstab-model/1"
_DEG = math.pi / 180.0
R2_TOLERANCE = 0.02  # a given r2 that disagrees with the planform by more than 2% is an error
_CHORD_MEAN_TOLERANCE = 0.02  # a tabulated chord/mean_chord must average to 1 within 2%


class _Reader:
    """Typed access to one TOML table that tracks which keys were used."""

    def __init__(self, table: dict, path: str, file: str):
        if not isinstance(table, dict):
            raise ModelFileError(f"got {table!r}; expected a table", file=file, key=path or None)
        self.table, self.path, self.file, self.used = table, path, file, set()

    def key(self, k: str) -> str:
        return f"{self.path}.{k}" if self.path else k

    def error(self, k: str, msg: str) -> ModelFileError:
        return ModelFileError(msg, file=self.file, key=self.key(k))

    def has(self, k: str) -> bool:
        return k in self.table

    def raw(self, k: str, default=None, required=False):
        if k not in self.table:
            if required:
                present = ", ".join(sorted(map(str, self.table))) or "nothing"
                where = f"[{self.path}]" if self.path else "the top level"
                raise self.error(k, f"missing; this key is required (present in {where}: {present})")
            return default
        self.used.add(k)
        return self.table[k]

    def number(self, k, unit, *, default=None, required=False, lo=None, hi=None, lo_open=False, hi_open=False):
        v = self.raw(k, default, required)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(k, f"got {v!r}; expected a number [{unit}]")
        v = float(v)
        if not math.isfinite(v):
            raise self.error(k, f"got {v!r}; expected a finite number [{unit}]")
        bad_lo = lo is not None and (v <= lo if lo_open else v < lo)
        bad_hi = hi is not None and (v >= hi if hi_open else v > hi)
        if bad_lo or bad_hi:
            lb = "(" if lo_open else "["
            rb = ")" if hi_open else "]"
            rng = f"{lb}{'-inf' if lo is None else lo}, {'inf' if hi is None else hi}{rb}"
            raise self.error(k, f"got {v!r}; expected a value in {rng} [{unit}]")
        return v

    def positive(self, k, unit, **kw):
        return self.number(k, unit, lo=0.0, lo_open=True, **kw)

    def string(self, k, *, default=None, required=False, choices=None):
        v = self.raw(k, default, required)
        if v is None:
            return None
        if not isinstance(v, str):
            raise self.error(k, f"got {v!r}; expected a string")
        if choices and v not in choices:
            raise self.error(k, f"got {v!r}; expected one of {list(choices)}")
        return v

    def sub(self, k, *, required=False):
        v = self.raw(k, None, required)
        return None if v is None else _Reader(v, self.key(k), self.file)

    def finish(self):
        extra = sorted(set(self.table) - self.used)
        if extra:
            raise self.error(extra[0], f"unknown key (value {self.table[extra[0]]!r}); not part of {MODEL_FORMAT}"
                             + (f" table [{self.path}]" if self.path else ""))


def read_toml(path: Path) -> dict:
    """Parse a TOML file, turning syntax errors into :class:`ModelFileError` (with the line)."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ModelFileError(f"cannot read file: {exc.strerror}", file=str(path)) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"TOML syntax error: {exc}", file=str(path)) from None


def _series(r: _Reader, k: str) -> FourierSeries | None:
    s = r.sub(k)
    if s is None:
        return None
    mean = s.number("mean", "deg", default=0.0)
    has_cs = s.has("cos") or s.has("sin")
    if has_cs and s.has("harmonics"):
        raise s.error("harmonics", "give either cos/sin or harmonics, not both")
    cos, sin = [], []
    if s.has("harmonics"):
        h = s.raw("harmonics")
        if not isinstance(h, list) or not all(isinstance(p, list) and len(p) == 2 for p in h):
            raise s.error("harmonics", f"got {h!r}; expected a list of [amplitude deg, phase deg] pairs")
        for amp, ph in h:
            if not all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in (amp, ph)):
                raise s.error("harmonics", f"got {[amp, ph]!r}; expected finite [amplitude deg, phase deg]")
            cos.append(amp * math.cos(ph * _DEG) * _DEG)
            sin.append(-amp * math.sin(ph * _DEG) * _DEG)
    else:
        for name, out in (("cos", cos), ("sin", sin)):
            v = s.raw(name, [])
            if not isinstance(v, list) or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v
            ):
                raise s.error(name, f"got {v!r}; expected a list of finite numbers [deg]")
            out.extend(x * _DEG for x in v)
        n = max(len(cos), len(sin))
        cos += [0.0] * (n - len(cos))
        sin += [0.0] * (n - len(sin))
    s.finish()
    return FourierSeries(mean * _DEG, tuple(cos), tuple(sin))


def _kinematics(r: _Reader, is_first: bool, frequency: float | None):
    freq = r.positive("frequency", "Hz", required=is_first)
    if not is_first and freq is not None and abs(freq - frequency) > 1e-12 * frequency:
        raise r.error("frequency", f"got {freq!r}; all pairs share the first pair's frequency {frequency!r} Hz")
    beta = r.number("stroke_plane_angle", "deg", required=True, lo=-90.0, hi=180.0)
    phase = r.number("phase", "deg", default=0.0)
    if is_first and phase != 0.0:
        raise r.error("phase", f"got {phase!r}; the first pair is the phase reference, expected 0 deg")
    f = r.sub("fourier")
    if f is not None:
        for k in ("stroke_amplitude", "mean_stroke_angle", "aoa_downstroke", "aoa_upstroke",
                  "rotation_duration", "rotation_timing", "positional_waveform", "triangular_sharpness",
                  "acceleration_duration"):
            if r.has(k):
                raise r.error(k, "not allowed together with [fourier] kinematics")
        pos = _series(f, "positional")
        pitch = _series(f, "pitch")
        if pos is None:
            raise f.error("positional", "missing; Fourier kinematics need a positional series [deg]")
        if pitch is None:
            raise f.error("pitch", "missing; Fourier kinematics need a pitch series [deg]")
        dev = _series(f, "deviation") or FourierSeries()
        f.finish()
        kin = FourierKinematics(beta * _DEG, pos, pitch, dev, phase * _DEG)
        amp = kin.stroke_amplitude / _DEG
        if not (0.0 < amp <= 180.0):
            raise f.error("positional", f"peak-to-peak {amp:.4g} deg; expected a stroke amplitude in (0, 180] deg")
    else:
        waveform = r.string("positional_waveform", default="harmonic", choices=("harmonic", "triangular", "trapezoidal"))
        sharp = r.number("triangular_sharpness", "-", default=0.9, lo=0.0, hi=1.0, lo_open=True, hi_open=True)
        accel = r.number("acceleration_duration", "fraction of period", default=0.2, lo=0.0, hi=0.5, lo_open=True)
        if waveform != "triangular" and r.has("triangular_sharpness"):
            raise r.error("triangular_sharpness", "only used with positional_waveform = 'triangular'")
        if waveform != "trapezoidal" and r.has("acceleration_duration"):
            raise r.error("acceleration_duration", "only used with positional_waveform = 'trapezoidal'")
        kin = ParametricKinematics(
            stroke_plane_angle=beta * _DEG,
            stroke_amplitude=r.number("stroke_amplitude", "deg", required=True, lo=0.0, hi=180.0, lo_open=True) * _DEG,
            mean_stroke_angle=r.number("mean_stroke_angle", "deg", default=0.0, lo=-90.0, hi=90.0) * _DEG,
            aoa_downstroke=r.number("aoa_downstroke", "deg", required=True, lo=0.0, hi=90.0) * _DEG,
            aoa_upstroke=r.number("aoa_upstroke", "deg", required=True, lo=0.0, hi=90.0) * _DEG,
            rotation_duration=r.number("rotation_duration", "fraction of period", default=0.2, lo=0.0, hi=0.5, lo_open=True),
            rotation_timing=r.number("rotation_timing", "fraction of period", default=0.0, lo=-0.25, hi=0.25),
            phase=phase * _DEG,
            waveform=waveform,
            sharpness=sharp,
            acceleration_duration=accel,
        )
    r.finish()
    return kin, freq


def _planform(r: _Reader) -> Planform:
    spec = r.raw("planform", required=True)
    if isinstance(spec, str):
        if spec not in ("ellipse", "rectangle"):
            raise r.error("planform", f"got {spec!r}; expected 'ellipse', 'rectangle' or a table {{r = [r/R], chord = [c/c_mean]}}")
        return Planform(spec)
    p = _Reader(spec, r.key("planform"), r.file)
    vals = {}
    for k, unit in (("r", "r/R"), ("chord", "chord/mean_chord")):
        v = p.raw(k, required=True)
        if not isinstance(v, list) or len(v) < 2 or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v
        ):
            raise p.error(k, f"got {v!r}; expected a list of at least two finite numbers [{unit}]")
        vals[k] = [float(x) for x in v]
    p.finish()
    rr, cc = vals["r"], vals["chord"]
    if len(rr) != len(cc):
        raise p.error("chord", f"has {len(cc)} values but r has {len(rr)}")
    if rr[0] != 0.0 or rr[-1] != 1.0 or any(b <= a for a, b in zip(rr, rr[1:])):
        raise p.error("r", f"got {rr!r}; expected r/R increasing strictly from 0 to 1")
    if any(c < 0 for c in cc):
        raise p.error("chord", f"got {cc!r}; expected non-negative chord/mean_chord")
    pl = Planform("table", tuple(rr), tuple(cc))
    mean = pl.moment(0)
    if abs(mean - 1.0) > _CHORD_MEAN_TOLERANCE:
        raise p.error("chord", f"averages {mean:.4f} over r/R; expected 1 within {_CHORD_MEAN_TOLERANCE:.0%} (chord/mean_chord)")
    return Planform("table", tuple(rr), tuple(c / mean for c in cc))


def _wing(r: _Reader, index: int, frequency: float | None):
    name = r.string("name", default=f"pair {index}")
    length = r.positive("length", "m", required=True)
    chord = r.positive("mean_chord", "m", required=True)
    planform = _planform(r)
    r2 = r.number("r2", "r2/R", lo=0.0, hi=1.0, lo_open=True)
    if r2 is not None and abs(r2 - planform.r2) > R2_TOLERANCE * planform.r2:
        raise r.error("r2", f"got {r2!r}; the planform gives r2/R = {planform.r2:.4f} (expected agreement within {R2_TOLERANCE:.0%})")
    root = r.raw("root", required=True)
    if not isinstance(root, list) or len(root) != 3 or not all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in root
    ):
        raise r.error("root", f"got {root!r}; expected [x, y, z] finite numbers [m] (stability axes, from the CG)")
    airfoil = airfoil_from_spec(r.raw("airfoil", default="dickinson1999"), file=r.file, key=r.key("airfoil"))
    interference = r.number("interference", "-", default=0.0, lo=0.0, hi=2.0)
    if index == 0 and interference:
        raise r.error("interference", "the first pair sees no upstream pair; expected 0 or absent")
    kin_r = r.sub("kinematics", required=True)
    kin, freq = _kinematics(kin_r, index == 0, frequency)
    r.finish()
    pair = WingPair(name, length, chord, planform, tuple(float(x) for x in root), airfoil, kin, interference)
    return pair, freq


def flyer_from_dict(data: dict, *, file: str = "<model>", key: str = "") -> Flyer:
    """Build a :class:`Flyer` from parsed TOML ``data`` (``file`` only labels error messages)."""
    top = _Reader(data, "", file)
    fmt = top.raw("format", required=True)
    if fmt != MODEL_FORMAT:
        raise top.error("format", f"got {fmt!r}; expected {MODEL_FORMAT!r}")
    name = top.string("name", required=True)
    source = top.string("source", required=True)
    env_r = top.sub("environment")
    env = Environment()
    if env_r is not None:
        env = Environment(
            env_r.positive("air_density", "kg m^-3", default=1.225), env_r.positive("gravity", "m s^-2", default=9.81)
        )
        env_r.finish()
    b = top.sub("body", required=True)
    chi = b.number("body_angle", "deg", lo=-90.0, hi=90.0)
    body = Body(b.positive("mass", "kg", required=True), b.positive("pitch_inertia", "kg m^2", required=True),
                None if chi is None else chi * _DEG)
    b.finish()
    wings_raw = top.raw("wings", required=True)
    if not isinstance(wings_raw, list) or not wings_raw:
        raise top.error("wings", f"got {wings_raw!r}; expected one or more [[wings]] tables")
    wings, frequency = [], None
    for i, w in enumerate(wings_raw):
        pair, freq = _wing(_Reader(w, f"wings[{i}]", file), i, frequency)
        if i == 0:
            frequency = freq
        wings.append(pair)
    controls = DEFAULT_TRIM_CONTROLS
    t = top.sub("trim")
    if t is not None:
        c = t.raw("controls", default=list(DEFAULT_TRIM_CONTROLS))
        if not isinstance(c, list) or not all(isinstance(x, str) for x in c) or len(set(c)) != len(c):
            raise t.error("controls", f"got {c!r}; expected a list of distinct control names")
        if len(c) != 3:
            raise t.error("controls", f"got {len(c)} controls {c!r}; hover trim needs exactly three, one each "
                          "for X, Z and M")
        controls = tuple(c)
        t.finish()
    top.finish()
    try:
        return Flyer(name, source, body, tuple(wings), frequency, env, controls, key)
    except ModelFileError as exc:
        raise ModelFileError(exc.detail, file=file, key=exc.key) from None


def builtin_path(name: str) -> Path | None:
    """Path of a built-in model file, or None."""
    p = resources.files("models") / "data" / f"{name}.toml"
    return Path(str(p)) if p.is_file() else None


def builtin_models() -> dict[str, Path]:
    """Built-in model names and their files."""
    d = resources.files("models") / "data"
    return {Path(str(p)).stem: Path(str(p)) for p in sorted(d.iterdir(), key=lambda q: q.name) if p.name.endswith(".toml")}


def load_model(name_or_path: str | Path) -> Flyer:
    """Load a built-in model by name or a model file by path."""
    p = builtin_path(str(name_or_path)) if isinstance(name_or_path, str) and "/" not in name_or_path and not str(name_or_path).endswith(".toml") else None
    key = str(name_or_path) if p is not None else Path(name_or_path).stem
    path = p or Path(name_or_path)
    if p is None and not path.exists():
        raise ModelFileError(
            f"no such file, and not a built-in model (built-ins: {', '.join(builtin_models())})",
            file=str(name_or_path),
        )
    return flyer_from_dict(read_toml(path), file=str(path), key=key)
