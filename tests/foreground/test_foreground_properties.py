"""Property tests: any coefficient vector of degree <= 8 is recovered from its own spectrum."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from eorinfer.foreground import LinLogForeground, LogPolyForeground

NU = np.arange(40.0, 201.0, 1.0)


@st.composite
def logpoly_case(draw):
    degree = draw(st.integers(0, 8))
    nu0 = draw(st.floats(50.0, 150.0))
    a0 = draw(st.floats(np.log(100.0), np.log(2e4)))
    a1 = draw(st.floats(-3.0, -2.0))
    rest = [draw(st.floats(-0.2, 0.2)) * 0.5**i for i in range(max(degree - 1, 0))]
    return degree, nu0, np.array([a0, a1, *rest][: degree + 1])


@settings(max_examples=40, deadline=None)
@given(logpoly_case())
def test_logpoly_round_trip(case):
    degree, nu0, a = case
    fg = LogPolyForeground(degree, nu0)
    t = fg(NU, a)
    b = fg.fit(NU, t)
    np.testing.assert_allclose(fg(NU, b), t, rtol=1e-11)
    np.testing.assert_allclose(b, a, atol=1e-8)


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 8), st.floats(50.0, 150.0), st.floats(-3.0, -2.0),
       st.lists(st.floats(-1e3, 1e3), min_size=9, max_size=9))
def test_linlog_round_trip(degree, nu0, beta, coeffs):
    fg = LinLogForeground(degree, nu0, beta)
    a = np.array(coeffs[: degree + 1])
    a[0] += 5e3
    t = fg(NU, a)
    b = fg.fit(NU, t)
    np.testing.assert_allclose(b, a, atol=1e-7 * np.max(np.abs(a)))
