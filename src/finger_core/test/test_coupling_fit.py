"""finger_core.coupling_fit: the Eq. 17 minimax quartic (LP), the alternation certificate,
and check_coupling_fit's refusals, on a fit file written by coupling_fit_yaml itself."""
import numpy as np
import pytest
import yaml

from finger_core.coupling import theta4_from_theta3
from finger_core.coupling_fit import (COUPLING_COEF_TOL, COUPLING_FIT_RANGE, COUPLING_OPTIMALITY_TOL,
                                      alternation_bound, check_coupling_fit, coupling_fit_error,
                                      coupling_fit_yaml, coupling_polycoef, stored_coupling_fit)
from finger_core.errors import ConfigError
from finger_core.geometry import CouplingParams


@pytest.fixture(scope='module')
def fit_file(tmp_path_factory):
    path = tmp_path_factory.mktemp('fit') / 'fit.yaml'
    path.write_text(coupling_fit_yaml())
    return str(path)


def _write_fit(path, fit_file, **over):
    d = dict(stored_coupling_fit(fit_file))
    d.update(over)
    d['range'], d['polycoef'] = list(d['range']), list(d['polycoef'])
    path.write_text(yaml.safe_dump(d))
    return str(path)


def test_the_lp_fit_is_minimax_and_certified(fit_file):
    c, err = coupling_polycoef()
    x = np.linspace(*COUPLING_FIT_RANGE, 501)
    exact = np.array([theta4_from_theta3(t) for t in x])
    assert np.abs(np.polynomial.polynomial.polyval(x, c) - exact).max() <= err + 1e-9
    worst, bound = coupling_fit_error(c)
    assert worst == err and 0.0 <= worst - bound < COUPLING_OPTIMALITY_TOL
    rec = stored_coupling_fit(fit_file)
    assert rec['polycoef'] == c and rec['max_error'] == err
    assert rec['coupling']['rho'] == CouplingParams().rho


def test_alternation_bound():
    """T5 equioscillates at 6 points; cos 4t has only 5 alternations."""
    t = np.linspace(np.pi, 0.0, 2001)   # holds the extrema k pi/5 of T5(cos t) = cos 5t
    assert alternation_bound(np.cos(5 * t)) == pytest.approx(1.0, abs=1e-12)
    assert alternation_bound(np.cos(4 * t)) == 0.0
    assert alternation_bound(-3.0 * np.cos(5 * t)) == pytest.approx(3.0, abs=1e-12)
    assert alternation_bound(np.zeros(10)) == 0.0


def test_check_coupling_fit_refuses_stale_or_wrong_fits(fit_file, tmp_path):
    c = stored_coupling_fit(fit_file)['polycoef']
    assert check_coupling_fit(np.array(c), 'm.xml', fit_file) == c
    # the geometry changed, the stored fit did not: refused, naming the key that changed
    with pytest.raises(ConfigError, match=r'^m\.xml: model\.dip_coupling: .*coupling\.rho = 1\.52.*'
                                          r'coupling\.rho = 1\.53'):
        check_coupling_fit(np.array(c), 'm.xml', fit_file, params=CouplingParams(rho=1.53))
    # the model's polycoef is not the stored fit
    with pytest.raises(ConfigError, match=r'model\.dip_coupling: polycoef must be the Eq\. 17 fit'):
        check_coupling_fit(np.array(c) + [0.0, 0.0, 2 * COUPLING_COEF_TOL, 0.0, 0.0], 'm.xml', fit_file)
    # a stored fit whose record was updated for a new geometry but whose coefficients were not
    coupling = dict(stored_coupling_fit(fit_file)['coupling'], rho=1.53)
    f = _write_fit(tmp_path / 'stale.yaml', fit_file, coupling=coupling)
    with pytest.raises(ConfigError, match='not the minimax fit'):
        check_coupling_fit(np.array(c), 'm.xml', f, params=CouplingParams(rho=1.53))
    # a stored fit (and model) that is not minimax, with a consistent max_error
    bumped = (c[0], c[1], c[2] + 1e-6, c[3], c[4])
    f = _write_fit(tmp_path / 'bumped.yaml', fit_file, polycoef=bumped,
                   max_error=coupling_fit_error(bumped)[0])
    with pytest.raises(ConfigError, match='not the minimax fit'):
        check_coupling_fit(np.array(bumped), 'm.xml', f)
    f = _write_fit(tmp_path / 'short.yaml', fit_file, polycoef=c[:4])
    with pytest.raises(ConfigError, match='malformed stored fit'):
        check_coupling_fit(np.array(c), 'm.xml', f)
    f = _write_fit(tmp_path / 'range.yaml', fit_file, range=[-1.5, 0.0])
    with pytest.raises(ConfigError, match=r'is over \(-1\.5, 0\.0\)'):
        check_coupling_fit(np.array(c), 'm.xml', f)
