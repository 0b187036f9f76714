"""Translational force-coefficient sets C_L(alpha), C_D(alpha) for revolving/flapping wings.

A set is either *symmetric* (a flat or symmetric section: ``alpha`` is the geometric angle of attack
folded to [0, pi/2] rad, and a wing moving trailing edge first is the mirror case, 180 deg - alpha) or
*signed* (a cambered section, a table whose angles start below zero: ``alpha`` in [-pi/2, pi/2] rad is
positive when the air meets the wing's ventral face and negative when it meets the dorsal face, as in
000's eq. (10) and Fig. 8; positive C_L lifts towards the dorsal side). Two simplifications of a
signed set: flow from the trailing edge (brief, at stroke reversals) uses the same table at the folded
angle with the face rule, and a table that stops short of +-90 deg is held at its end values.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ModelFileError, plain

_DEG = np.pi / 180.0
#: most points of a tabulated airfoil or planform (digitised curves use tens; the tables are
#: interpolated at every blade element and time step)
MAX_TABLE_POINTS = 1000


@dataclass(frozen=True)
class Airfoil:
    """A translational coefficient set.

    Parameters
    ----------
    name : str
        ``"dickinson1999"``, ``"azuma1985"`` or ``"table"``.
    alpha : tuple of float
        Tabulated angles of attack [rad] (only for ``"table"`` and ``"azuma1985"``): within [0, pi/2]
        for a symmetric set, starting below 0 (within [-pi/2, pi/2]) for a signed one.
    cl, cd : tuple of float
        Tabulated lift and drag coefficients [-].
    """

    name: str
    alpha: tuple = field(default=())
    cl: tuple = field(default=())
    cd: tuple = field(default=())

    @property
    def signed(self) -> bool:
        """True for a cambered (signed) set: its table starts at a negative angle of attack."""
        return bool(self.alpha) and self.alpha[0] < 0.0

    def coefficients(self, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Lift and drag coefficients at ``alpha`` [rad], element-wise (signed for a signed set)."""
        if self.name == "dickinson1999":
            # Dickinson, Lehmann & Sane (1999) robofly fit, alpha in degrees (as quoted by 003's
            # class of translational coefficient): C_L = 0.225 + 1.58 sin(2.13 a - 7.20 deg),
            # C_D = 1.92 - 1.55 cos(2.04 a - 9.82 deg).
            a = alpha / _DEG
            cl = 0.225 + 1.58 * np.sin((2.13 * a - 7.20) * _DEG)
            cd = 1.92 - 1.55 * np.cos((2.04 * a - 9.82) * _DEG)
            return cl, cd
        a = np.asarray(self.alpha)
        return np.interp(alpha, a, self.cl), np.interp(alpha, a, self.cd)


# 000, Fig. 8 ("Assumed aerodynamic characteristics of an airfoil", lift and drag against a signed
# angle of attack from -40 to 40 deg; the text: curves after Vogel 1967 and Jensen 1956, "modified to
# have the maximum lift coefficient of C_l,max = 1.8"). The figure is missing from our extraction; these
# breakpoints are the piecewise-linear reading of it in the public repository
# jpecquet/dragonfly-flight-control (its LCM coefficient module, cl_azuma1985 / cd_azuma1985; a
# third-party reading, not checked against the printed figure): C_L linear from (-20 deg, -1.1) to
# (25 deg, 1.8), flat at -1.1 from -50 to -20 deg and at 1.8 from 25 to 50 deg, then linear to 0.1 at
# -90 and 0 at 90 deg; C_D 0.2 from -25 to 10 deg, rising 0.04 per deg on either side (3.4 at 90 deg,
# the maximum of the dickinson1999 fit). Beyond +-40 deg both are that reading's extrapolation. The
# set is signed: 000's alpha = theta - phi (eq. 10) is negative when the air meets the dorsal face, as
# in the upstroke (Fig. 9B), where the cambered section lifts less (floor -1.1, zero lift at -2.9 deg).
_AZUMA_ALPHA_DEG = (-90.0, -50.0, -25.0, -20.0, 10.0, 25.0, 50.0, 90.0)
_AZUMA_CL = (0.1, -1.1, -1.1, -1.1, -1.1 + 30.0 * 2.9 / 45.0, 1.8, 1.8, 0.0)
_AZUMA_CD = (2.8, 1.2, 0.2, 0.2, 0.2, 0.8, 1.8, 3.4)


def airfoil_from_spec(spec, *, file: str | None = None, key: str = "airfoil") -> Airfoil:
    """Build an :class:`Airfoil` from a model-file value (name or table)."""
    if isinstance(spec, str):
        if spec == "dickinson1999":
            return Airfoil("dickinson1999")
        if spec == "azuma1985":
            return Airfoil(
                "azuma1985",
                tuple(np.array(_AZUMA_ALPHA_DEG) * _DEG),
                _AZUMA_CL,
                _AZUMA_CD,
            )
        raise ModelFileError(
            f"unknown airfoil {plain(spec)}; expected 'dickinson1999', 'azuma1985' or a table "
            "{alpha = [deg], cl = [...], cd = [...]}",
            file=file,
            key=key,
        )
    if isinstance(spec, dict):
        extra = set(spec) - {"alpha", "cl", "cd"}
        if extra:
            raise ModelFileError(
                f"unknown key(s) {sorted(extra)} in airfoil table; expected alpha [deg], cl, cd",
                file=file,
                key=key,
            )
        arrays = {}
        for k in ("alpha", "cl", "cd"):
            if k not in spec:
                raise ModelFileError("missing in airfoil table", file=file, key=f"{key}.{k}")
            v = spec[k]
            if not isinstance(v, list) or len(v) < 2 or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v
            ):
                raise ModelFileError(
                    f"got {plain(v)}; expected a list of at least two numbers", file=file, key=f"{key}.{k}"
                )
            if len(v) > MAX_TABLE_POINTS:
                raise ModelFileError(f"has {len(v)} values; at most {MAX_TABLE_POINTS} accepted", file=file,
                                     key=f"{key}.{k}")
            arr = np.asarray(v, dtype=float)
            if not np.all(np.isfinite(arr)):
                raise ModelFileError(f"got {plain(v)}; expected finite numbers", file=file, key=f"{key}.{k}")
            arrays[k] = arr
        if not (len(arrays["alpha"]) == len(arrays["cl"]) == len(arrays["cd"])):
            raise ModelFileError("alpha, cl and cd must have equal lengths", file=file, key=key)
        a = arrays["alpha"]
        if np.any(np.diff(a) <= 0) or a[0] < -90 or a[-1] > 90 or a[-1] <= 0:
            raise ModelFileError(
                f"got alpha = {plain(a)}; expected strictly increasing angles in [0, 90] deg (symmetric "
                "section) or, starting below 0, in [-90, 90] deg and reaching above 0 (cambered section, signed)",
                file=file,
                key=f"{key}.alpha",
            )
        return Airfoil("table", tuple(a * _DEG), tuple(arrays["cl"]), tuple(arrays["cd"]))
    raise ModelFileError(
        f"got {plain(spec)}; expected an airfoil name or a table", file=file, key=key
    )
