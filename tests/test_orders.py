"""The two-term expansion fit of an order of convergence (harness.orders.fit_expansion_order).

Checked on synthetic errors with a known expansion; the twin is the straight-line fit, which
misreads the same data (the reason the random-tree order property uses the expansion fit).
"""
import numpy as np
import pytest

from harness.orders import fit_expansion_order, fit_order

H = 0.1 / 2.0 ** np.arange(8)


@pytest.mark.parametrize("err, order", [
    (np.abs(H**4 - 30 * H**5), 4.0),       # opposite signs: two-point orders 6, 5, 2.7, 3.6, ...
    (H**4 + 40 * H**5, 4.0),               # superconvergent-looking range, then 4
    (H**3 * (1 + 2 * H), 3.0),
    (5 * H**5, 5.0),                       # no h^4 term: the next term's exponent is the order
    (np.abs(H**2 - 8 * H**3), 2.0),
    (1e-6 * (1 + H), 0.0),                 # a defect: converges to a constant
])
def test_expansion_fit_recovers_the_leading_order(err, order):
    fit = fit_expansion_order(H, err)
    assert fit.order == pytest.approx(order, abs=0.011) and fit.n == len(H) and fit.rms < 1e-6


def test_cancellation_is_located():
    e = np.abs(H**4 - 30 * H**5)            # a h^4 + b h^5 changes sign at h = 1/30
    fit = fit_expansion_order(H, e)
    assert fit.sign_change == int(np.sum(H > 1 / 30))


def test_twin_straight_line_fit_misreads_the_cancellation():
    e = np.abs(H**4 - 30 * H**5)
    two_point = np.log2(e[:-1] / e[1:])
    assert two_point.min() < 3.0 and two_point.max() > 5.5
    assert abs(fit_order(H, e).order - 4.0) > 0.1


def test_floor_and_too_few_samples():
    e = 1e-3 * H**4
    e[-2:] = 3e-15                          # at the floor: left out
    fit = fit_expansion_order(H, e, floor=1e-15)
    assert fit.n == len(H) - 2 and fit.order == pytest.approx(4.0, abs=0.011)
    assert np.isnan(fit_expansion_order(H[:3], e[:3]).order)



def test_fit_reports_its_range():
    e = 1e-3 * H**4
    e[0] = np.inf                            # a diverged sample is not used
    fit = fit_expansion_order(H, e)
    assert fit.n == len(H) - 1 and fit.x_max == H[1] and fit.x_min == H[-1]
