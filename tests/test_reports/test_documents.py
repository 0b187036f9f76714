"""The helpers that put numbers into the JSON documents and the text reports."""

import math

from reports.documents import complex_pair, complex_text, is_real


def test_complex_pair_is_json_ready():
    assert complex_pair(1 - 2j) == [1.0, -2.0] and complex_pair(3) == [3.0, 0.0]
    assert complex_pair(complex(math.inf, 0)) is None and complex_pair(complex(0, math.nan)) is None


def test_real_is_relative_to_the_modulus():
    # a root of 1e-20 per wingbeat with an imaginary part of 1e-22 is oscillatory, not real: an
    # absolute threshold (1e-14) would call it real
    assert not is_real(1e-20 + 1e-22j)
    assert is_real(2.0 + 1e-15j) and is_real(-0.5)
    assert complex_text(-0.5) == "-0.5" and complex_text(0.1 + 0.2j) == "+0.1+0.2i"
