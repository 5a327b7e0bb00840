import pytest

from finger_core.profile import min_jerk, min_jerk_fraction


def test_fraction_is_clamped_and_symmetric():
    assert min_jerk_fraction(0.0, 0.5) == 0.0 and min_jerk_fraction(-1.0, 0.5) == 0.0
    assert min_jerk_fraction(0.5, 0.5) == 1.0 and min_jerk_fraction(1.0, 0.5) == 1.0
    assert min_jerk_fraction(0.25, 0.5) == pytest.approx(0.5)
    for tau in (0.1, 0.3, 0.45):
        assert min_jerk(tau)[0] + min_jerk(1.0 - tau)[0] == pytest.approx(1.0, abs=1e-15)


def test_derivatives_match_finite_differences():
    h = 1e-6
    for tau in (0.05, 0.3, 0.5, 0.77, 0.95):
        s, ds, dds = min_jerk(tau)
        assert ds == pytest.approx((min_jerk(tau + h)[0] - min_jerk(tau - h)[0]) / (2 * h), rel=1e-6)
        assert dds == pytest.approx((min_jerk(tau + h)[1] - min_jerk(tau - h)[1]) / (2 * h),
                                    rel=1e-5, abs=1e-6)
