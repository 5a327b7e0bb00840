"""The Seraji 1994 law (impedance_controller.seraji) on a spring."""
import numpy as np
import pytest
from finger_core.testing import refused_key
from impedance_test_plant import FD, NORMAL, SURFACE, run_spring

from impedance_controller.seraji import SerajiAdaptiveAdmittanceController, SerajiParams

DEPTH = 1e-4


@pytest.mark.parametrize('k', [1e4, 8e4])
def test_seraji_adaptive_pid_drives_the_error_to_zero(k):
    p = SerajiParams(delta1=30.0)
    err, states = run_spring(SerajiAdaptiveAdmittanceController(p), k, depth=DEPTH, T=3.0)
    assert err[-1] < 1e-3
    assert np.all(np.isfinite(states[-1]['kp']))


def test_seraji_derivative_filter_follows_a_ramp():
    c = SerajiAdaptiveAdmittanceController(SerajiParams(gate='none', tau_d=0.005))
    x = SURFACE.copy()
    z = np.zeros(3)
    for i in range(200):                                      # Fe ramps at 10 N/s along n
        c.step(FD, 0.01 * i * NORMAL, x, x, z, z, 1e-3)
    # e = Fe - Fd (reaction convention) grows at 10 N/s along n
    np.testing.assert_allclose(c.state()['e_dot'], 10.0 * NORMAL, rtol=1e-6)


@pytest.mark.parametrize('cls, kw, key', [
    (SerajiParams, {'tau_d': 0.0}, 'tau_d'), (SerajiParams, {'alpha2': -1.0}, 'alpha2'),
    (SerajiParams, {'kd0': float('nan')}, 'kd0'), (SerajiParams, {'length_unit': 'km'}, 'length_unit'),
])
def test_seraji_params_validation_names_the_key(cls, kw, key):
    assert refused_key(cls, **kw) == key
