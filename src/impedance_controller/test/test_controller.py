"""The factory and the common interface: one YAML key swaps the law."""
import numpy as np
import pytest
from finger_core.errors import ConfigError, InputError
from impedance_test_plant import run_spring

from impedance_controller.controller import make_force_controller, make_params
from impedance_controller.registry import BUILTIN_LAWS

ARGS = (np.array([-3.0, 6.0, 0.0]), np.array([-1.0, 2.0, 0.1]), np.array([0.05, 0.07, 0.0]),
        np.array([0.0501, 0.0699, 0.0]), np.array([0.001, -0.002, 0.0]),
        np.array([0.0, -0.001, 0.0]), 1e-3)


@pytest.mark.parametrize('name', sorted(BUILTIN_LAWS))
def test_every_law_has_the_common_interface(name):
    c = make_force_controller(name, {})
    xr = c.step(*ARGS)
    assert xr.shape == (3,) and np.all(np.isfinite(xr))
    s = c.state()
    assert {'e', 'offset', 'contact', 'active'} <= set(s)
    for k, v in s.items():
        assert isinstance(v, np.ndarray) and np.all(np.isfinite(v)), k
    np.testing.assert_allclose(s['offset'], xr - ARGS[2], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s['e'], ARGS[1] - ARGS[0])           # reaction convention


@pytest.mark.parametrize('name', sorted(BUILTIN_LAWS))
def test_every_law_is_deterministic_and_resets(name):
    rng = np.random.default_rng(7)
    seq = [tuple(a + rng.normal(0, 1e-4, 3) if i < 6 else a for i, a in enumerate(ARGS))
           for _ in range(300)]
    c = make_force_controller(name, {'gate': 'none'} if name != 'classical' else {})
    a = np.array([c.step(*s) for s in seq])
    c.reset()
    b = np.array([c.step(*s) for s in seq])
    d = make_force_controller(name, {'gate': 'none'} if name != 'classical' else {})
    e = np.array([d.step(*s) for s in seq])
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(a, e)


@pytest.mark.parametrize('name', sorted(BUILTIN_LAWS))
@pytest.mark.parametrize('arg', range(7))
def test_every_law_refuses_bad_input(name, arg):
    c = make_force_controller(name, {})
    for bad in ([np.nan, 0, 0], [0, 0], None, 'abc') if arg < 6 else (np.inf, 0.0, -1.0, None):
        args = list(ARGS)
        args[arg] = bad
        with pytest.raises(InputError):
            c.step(*args)


def test_unknown_name_and_key_raise_config_errors_naming_them():
    with pytest.raises(ConfigError) as info:
        make_force_controller('lasky', {}, source='s.yaml', key_prefix='controller.')
    assert info.value.key == 'controller.name' and 'lasky' in str(info.value)
    assert str(info.value).startswith('s.yaml: ')
    with pytest.raises(ConfigError) as info:
        make_force_controller('adaptive', {'sigma_2': 0.1}, source='s.yaml',
                              key_prefix='controller.params.')
    assert info.value.key == 'controller.params.sigma_2' and info.value.source == 's.yaml'
    with pytest.raises(ConfigError) as info:
        make_force_controller('classical', {'Kd': -1}, source='s.yaml')
    assert info.value.key == 'Kd' and info.value.source == 's.yaml'
    with pytest.raises(ConfigError) as info:
        make_force_controller('jung', {'eta': 'fast'})
    assert info.value.key == 'eta'


def test_yaml_style_params_are_accepted():
    p = make_params('adaptive', {'Md': 150, 'Bd': [1000, 2000, 3000], 'sigma2': 0.0005,
                                 'gate': 'none', 'length_unit': 'm', 'force_sign': 1})
    assert p.Md == (150.0,) * 3 and p.Bd == (1000.0, 2000.0, 3000.0) and p.sigma2 == 0.0005
    assert p.gate == 'none' and p.length_unit == 'm' and p.force_sign == 1


@pytest.mark.parametrize('name', sorted(BUILTIN_LAWS))
def test_set_params_keeps_the_state_and_takes_the_new_gains(name):
    extra = {} if name == 'classical' else {'gate': 'none'}
    a = make_force_controller(name, extra)
    for _ in range(50):
        a.step(*ARGS)
    before = a.state()
    a.set_params(make_params(name, extra))            # same gains: nothing changes
    after = a.state()
    for k in before:
        np.testing.assert_array_equal(before[k], after[k])
    b = make_force_controller(name, extra)
    for _ in range(50):
        b.step(*ARGS)
    np.testing.assert_array_equal(a.step(*ARGS), b.step(*ARGS))
    gain = {'adaptive': {'beta1': 5.0}, 'adaptive_rls': {'beta1': 5.0}, 'classical': {'Kd': 50.0}, 'jung': {'eta': 0.01},
            'seraji': {'alpha1': 5.0}}[name]
    a.set_params(make_params(name, dict(extra, **gain)))
    assert not np.array_equal(a.step(*ARGS), b.step(*ARGS))
    with pytest.raises(ConfigError):
        a.set_params(make_params('classical' if name != 'classical' else 'jung', {}))


def test_set_params_with_another_length_unit_resets():
    a = make_force_controller('adaptive', {'gate': 'none'})
    for _ in range(50):
        a.step(*ARGS)
    a.set_params(make_params('adaptive', {'gate': 'none', 'length_unit': 'm'}))
    np.testing.assert_array_equal(a.state()['kp'], 0.0)


@pytest.mark.parametrize('k', [1e4, 8e4])
def test_every_adaptive_law_beats_classical(k):
    classical, _ = run_spring(BUILTIN_LAWS['classical'](), k, depth=1e-4)
    jung, _ = run_spring(BUILTIN_LAWS['jung'](), k, depth=1e-4)
    seraji, _ = run_spring(BUILTIN_LAWS['seraji'](), k, depth=1e-4)
    assert classical[-1] > 1.0
    assert jung[-1] < 0.01 * classical[-1] and seraji[-1] < 0.5 * classical[-1]
