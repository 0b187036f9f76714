"""Reference scales of the nondimensional longitudinal equations (004, eqs. 2-3; docs/axes-and-scales.md).

``c`` is the mean chord of the first pair, ``U = 2 Phi n r2`` of the first pair, ``t_w = 1/n`` and
``S_t`` the area of all wings.
"""

from __future__ import annotations

from dataclasses import dataclass

from models.flyer import Flyer


@dataclass(frozen=True)
class ReferenceScales:
    """Scales of 004's nondimensionalisation, with ``m+``, ``I_y+`` and ``g+``.

    Parameters
    ----------
    U_ref : float
        Reference velocity ``U = 2 Phi n r2`` [m s^-1].
    c_ref : float
        Reference length, first pair's mean chord [m].
    t_ref : float
        Reference time, the wingbeat period ``1/n`` [s].
    S_ref : float
        Total wing area ``S_t`` [m^2].
    air_density : float
        ``rho`` [kg m^-3].
    mass, pitch_inertia, gravity : float
        ``m`` [kg], ``I_y`` [kg m^2], ``g`` [m s^-2].
    """

    U_ref: float
    c_ref: float
    t_ref: float
    S_ref: float
    air_density: float
    mass: float
    pitch_inertia: float
    gravity: float

    @classmethod
    def from_flyer(cls, flyer: Flyer) -> "ReferenceScales":
        """The scales of ``flyer`` (004, text after eq. 3)."""
        first = flyer.wings[0]
        U = 2.0 * first.kinematics.stroke_amplitude * flyer.frequency * first.r2
        return cls(U, first.mean_chord, 1.0 / flyer.frequency, flyer.total_wing_area,
                   flyer.environment.air_density, flyer.body.mass, flyer.body.pitch_inertia,
                   flyer.environment.gravity)

    @property
    def frequency(self) -> float:
        """Wingbeat frequency ``n`` [Hz]."""
        return 1.0 / self.t_ref

    @property
    def force(self) -> float:
        """Force scale ``rho U^2 S_t / 2`` [N]."""
        return 0.5 * self.air_density * self.U_ref**2 * self.S_ref

    @property
    def moment(self) -> float:
        """Moment scale ``rho U^2 S_t c / 2`` [N m]."""
        return self.force * self.c_ref

    @property
    def m_plus(self) -> float:
        """``m+ = m / (rho U S_t t_w / 2)``."""
        return self.mass / (0.5 * self.air_density * self.U_ref * self.S_ref * self.t_ref)

    @property
    def Iy_plus(self) -> float:
        """``I_y+ = I_y / (rho U^2 S_t c t_w^2 / 2)``."""
        return self.pitch_inertia / (self.moment * self.t_ref**2)

    @property
    def g_plus(self) -> float:
        """``g+ = g t_w / U``."""
        return self.gravity * self.t_ref / self.U_ref

    def derivative_scale(self, row: str, col: str) -> float:
        """Divide a dimensional derivative by this to make it nondimensional (docs/axes-and-scales.md).

        ``X_u+ = X_u/(rho U S_t/2)``, ``X_q+ = X_q/(rho U^2 S_t t_w/2)``, ``M_u+ = M_u/(rho U S_t c/2)``,
        ``M_q+ = M_q/(rho U^2 S_t c t_w/2)``.
        """
        base = self.force if row in ("X", "Z") else self.moment
        per = {"u": self.U_ref, "w": self.U_ref, "q": 1.0 / self.t_ref}[col]
        return base / per

    def as_dict(self) -> dict:
        """The JSON ``reference`` block (SI)."""
        return {"U_ref": self.U_ref, "c_ref": self.c_ref, "t_ref": self.t_ref, "S_ref": self.S_ref,
                "m_plus": self.m_plus, "Iy_plus": self.Iy_plus, "g_plus": self.g_plus}
