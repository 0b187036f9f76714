"""r2 from planforms against closed forms."""

import math

import pytest

from models.planform import Planform

# analytic r2/R: ellipse chord ∝ sqrt(1-(2r-1)^2) is a semicircle density on [0,1] with mean 1/2 and
# variance 1/16, so r2^2 = 1/4 + 1/16 -> sqrt(5)/4; rectangle: r2^2 = 1/3
ROUND_OFF = 1e-9


def test_ellipse_r2():
    assert math.isclose(Planform("ellipse").r2, math.sqrt(5) / 4, rel_tol=ROUND_OFF)
    assert math.isclose(Planform("ellipse").r1, 0.5, rel_tol=ROUND_OFF)


def test_rectangle_r2():
    assert math.isclose(Planform("rectangle").r2, 1 / math.sqrt(3), rel_tol=ROUND_OFF)


def test_triangle_table_r2():
    # chord falling linearly from 2 at the hinge to 0 at the tip (mean 1): int r^2 (2 - 2r) = 1/6
    p = Planform("table", (0.0, 1.0), (2.0, 0.0))
    # the table is integrated on a 4001-point trapezoid grid: error ~ 1/4000^2
    assert math.isclose(p.r2, math.sqrt(1 / 6), rel_tol=1e-6)


@pytest.mark.parametrize("kind", ["ellipse", "rectangle"])
def test_stations_integrate_moments(kind):
    p = Planform(kind)
    r, w = p.stations(12)
    # Gauss-Legendre in t integrates these analytic integrands to round-off at 12 points
    assert math.isclose(sum(w * r**2 * p.chord_ratio(r)), p.moment(2), rel_tol=1e-12)
