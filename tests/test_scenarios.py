"""Scenario acceptance of issue #4: the paper's five experiments in the embedded runner with the
tuned adaptive controller (its gains: config/impedance_controller.yaml).

Runs are deterministic, so the thresholds are the acceptance numbers themselves. Each scenario
runs once per session (the ``finger_run`` fixture of the project's pytest plugin,
``finger_bringup.testing``, caches embedded runs); the whole file simulates ~7 s.
Results and the reasons for the tuned gains: docs/results.md, docs/deviations.md
"Controller tuning".
"""
from __future__ import annotations

import numpy as np
import pytest

from finger_bringup.embedded import run_embedded
from finger_bringup.report import LAWS, list_variants, load_variant_scenario, variant_overrides
from finger_bringup.scenario import load_node_defaults, load_scenario
from impedance_controller.adaptive import ADAPTIVE_GAINS, AdaptiveParams


@pytest.fixture
def runs(finger_run):
    """``runs(scenario, variant='adaptive') -> (Scenario, TimeSeries, metrics)`` (embedded)."""
    def get(name: str, variant: str = 'adaptive'):
        run = finger_run(name, variant=variant)
        return run.scenario, run.timeseries, run.metrics
    return get


# ------------------------------------------------------------------ configuration
def test_the_tuned_variants_only_select_a_law():
    """config/impedance_controller.yaml is the one source of the tuned gains: the variant of
    each law names the law and repeats none of its gains."""
    assert load_node_defaults('impedance_controller')['controller'] == 'adaptive'
    for law in LAWS:
        assert variant_overrides(law) == {'impedance_controller': {'controller': law}}


def test_adaptive_paper_variant_holds_the_printed_gains():
    paper = AdaptiveParams()          # the dataclass defaults are Section 4.1's numbers
    gains = variant_overrides('adaptive_paper')['impedance_controller']['adaptive']
    for key in ADAPTIVE_GAINS + ('Md', 'Bd', 'Kd'):
        want = getattr(paper, key)
        assert tuple(gains[key]) == want if isinstance(want, tuple) else gains[key] == want, key


def test_every_variant_is_valid_on_every_scenario():
    variants = list_variants()
    assert {'adaptive', 'adaptive_paper', 'classical', 'jung', 'seraji'} <= set(variants)
    for v in variants:
        for name in ('free_space', 'contact_10k', 'moving_surface'):
            scenario = load_scenario(name, variant_overrides(v))
            assert scenario.config['impedance_controller']['ImpedanceNodeParams'].controller in LAWS


# ------------------------------------------------------------------ the paper's claims
def test_free_space_is_pure_position_control_within_0_01_rad_at_0_6_s(runs):
    scenario, ts, m = runs('free_space')
    assert tuple(scenario.config['impedance_controller']['ImpedanceNodeParams'].desired_force) == (0, 0, 0)
    assert m['max_joint_error_at_0.6s'] < 0.01, m
    assert not np.any(ts['contact'] > 0.5)


@pytest.mark.parametrize('name', ['contact_10k', 'contact_80k'])
def test_contact_force_error_below_the_goal_at_both_stiffnesses(runs, name):
    _, _, m = runs(name)
    assert 0.47 <= m['first_contact_time'] <= 0.50, m
    assert m['mean_error_norm'] < 0.5, m           # the paper's claim
    assert m['mean_error_norm'] < 0.2, m           # the goal
    # the loop sees the finger (~1.9 kN/m along n), not the surface: docs/model.md
    assert 1800.0 < m['fingertip_stiffness_n'] < 2000.0
    assert m['loop_stiffness_n'] < m['fingertip_stiffness_n']


def test_surface_step_overshoot_and_settling(runs):
    _, ts, m = runs('surface_step')
    assert m['mean_error_norm'] < 0.5, m           # converged before the step
    ox, oy, _ = m['overshoot_percent']
    assert ox <= 70.0 and oy <= 70.0, m
    assert m['settling_time'] <= 0.02, m


def test_surface_step_does_not_kick_the_contact_within_one_period(runs):
    """The 5 ms ramp starts at 0.65 s: the cylinder hangs on its spring, so the force may only
    change by what the mount's damper and spring transmit in 1 ms (it once jumped 2.4 N
    because re-pinning the mount teleported the cylinder's velocity)."""
    _, ts, _ = runs('surface_step')
    i = int(np.searchsorted(ts['t'], 0.65 - 1e-12))
    jump = np.linalg.norm(ts['fe'][i] - ts['fe'][i - 1])
    assert jump < 1.0, jump


def test_moving_surface_force_error(runs):
    _, _, m = runs('moving_surface')
    assert m['mean_error_norm'] < 0.5, m


def test_classical_impedance_keeps_a_steady_state_error_in_contact(runs):
    _, ts, m = runs('contact_10k', 'classical')
    err = np.linalg.norm(ts['fd'] - ts['fe'], axis=1)
    t = ts['t']
    late = err[t >= 0.9]
    assert m['mean_error_norm'] > 1.0, m
    assert late.min() > 1.0                                   # still far from Fd at the end
    assert abs(err[t >= 0.8][0] - late[-1]) < 0.05 * late[-1]  # and no longer converging
    _, _, ma = runs('contact_10k')
    assert ma['mean_error_norm'] < 0.05 * m['mean_error_norm']


def test_two_runs_of_a_scenario_are_bit_identical(runs):
    scenario, ts, _ = runs('surface_step')
    again = run_embedded(load_variant_scenario('surface_step', 'adaptive'))
    assert ts.equal_bits(again)
