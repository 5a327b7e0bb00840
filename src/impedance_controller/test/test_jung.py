"""The Jung et al. 2004 law (impedance_controller.jung) on a spring."""
import numpy as np
import pytest
from finger_core.testing import refused_key
from impedance_test_plant import FD, SURFACE, run_spring

from impedance_controller.jung import JungAdaptiveImpedanceController, JungParams

DEPTH = 1e-4


@pytest.mark.parametrize('k', [1e4, 8e4])
def test_jung_tracks_the_force_exactly_without_knowing_the_stiffness(k):
    err, states = run_spring(JungAdaptiveImpedanceController(JungParams()), k, depth=DEPTH, T=3.0)
    assert err[0] > 1.0
    assert err[-1] < 1e-3
    assert np.all(np.isfinite(states[-1]['phi']))


@pytest.mark.parametrize('k', [1e4, 8e4])
def test_jung_is_insensitive_to_where_the_surface_is(k):
    # Kd = 0: any reference depth gives the same steady force
    a, _ = run_spring(JungAdaptiveImpedanceController(JungParams()), k, depth=5e-5, T=3.0)
    b, _ = run_spring(JungAdaptiveImpedanceController(JungParams()), k, depth=3e-4, T=3.0)
    assert a[-1] < 1e-3 and b[-1] < 1e-3


def test_jung_phi_update_uses_the_previous_samples_error():
    c = JungAdaptiveImpedanceController(JungParams(gate='none'))
    x = SURFACE.copy()
    z = np.zeros(3)
    c.step(FD, z, x, x, z, z, 1e-3)
    np.testing.assert_array_equal(c.state()['phi'], 0.0)      # Φ_0 = 0: no previous error
    c.step(FD, z, x, x, z, z, 1e-3)
    e = -FD                                                   # applied-force error (N)
    np.testing.assert_allclose(c.state()['phi'], 1e-3 * 0.0025 * e / 1.0, rtol=1e-12)   # m/s


def test_jung_allows_zero_target_stiffness_by_default():
    assert JungParams().Kd == (0.0, 0.0, 0.0)



@pytest.mark.parametrize('cls, kw, key', [
    (JungParams, {'Md': 0.0}, 'Md'), (JungParams, {'Kd': -1.0}, 'Kd'),
    (JungParams, {'eta': -0.1}, 'eta'), (JungParams, {'gate': 'x'}, 'gate'),
])
def test_jung_params_validation_names_the_key(cls, kw, key):
    assert refused_key(cls, **kw) == key
