"""Metrics of metrics.py on synthetic time series, the fingertip stiffness, and the report's
table and controller variants (no simulation)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from finger_bringup import report
from finger_bringup.metrics import (contact_metrics, fingertip_stiffness, first_contact_time,
                                    free_space_metrics, scenario_metrics, step_metrics)
from finger_bringup.timeseries import TimeSeries
from finger_core.errors import ConfigError

FD = np.array([-3.0, 6.0, 0.0])
DT = 0.001


def series(t_end: float, fe_of_t, fd=FD) -> TimeSeries:
    n = int(round(t_end / DT)) + 1
    ts = TimeSeries(n)
    for i in range(n):
        t = i * DT
        fe = np.asarray(fe_of_t(t), dtype=float)
        ts.set_row(i, k=i, t=t, fd=fd, fe=fe, contact=float(np.linalg.norm(fe) > 0.1),
                   theta_d=np.zeros(4), theta_e=np.zeros(4))
    return ts


def test_contact_window_starts_0_1_s_after_first_contact():
    # no force before 0.48 s, then Fd with an error of 1 N on y until 0.58 s, exact afterwards
    def fe(t):
        if t < 0.48 - 1e-9:
            return np.zeros(3)
        return FD + ([0.0, -1.0, 0.0] if t < 0.58 - 1e-9 else 0.0)
    ts = series(1.0, fe)
    assert first_contact_time(ts) == pytest.approx(0.48)
    m = contact_metrics(ts)
    assert m['mean_error_norm'] == 0.0 and m['max_error_norm'] == 0.0
    m = contact_metrics(ts, settle=0.05)
    assert m['mean_error_norm'] == pytest.approx(50 / 471)      # 50 of the 471 samples 0.53..1.0
    assert m['mean_abs_error'][0] == 0.0


def test_no_contact_gives_nan_metrics():
    m = contact_metrics(series(0.2, lambda t: np.zeros(3)))
    assert m['first_contact_time'] is None and math.isnan(m['mean_error_norm'])


def step_force(overshoot: float, t_settle: float, t_step=0.65):
    """Fe = Fd, then from t_step a force rise of ``overshoot`` x Fd decaying linearly to 0 at
    t_step + t_settle / 0.95 (so it enters the 5 % band at t_step + t_settle)."""
    t_zero = t_settle / (1 - 0.05 / overshoot)

    def fe(t):
        s = t - t_step
        if s < 0 or s > t_zero:
            return FD.copy()
        return FD * (1 + overshoot * (1 - s / t_zero))
    return fe


def test_step_overshoot_is_the_excess_beyond_fd_and_settling_enters_the_band():
    ts = series(1.0, step_force(0.3, 0.015))
    m = step_metrics(ts, 0.65)
    assert m['overshoot_percent'][:2] == pytest.approx([30.0, 30.0])
    assert math.isnan(m['overshoot_percent'][2])           # Fd_z = 0: no relative overshoot
    assert m['peak_deviation_percent'][:2] == pytest.approx([30.0, 30.0])
    assert m['settling_time'] == pytest.approx(0.015, abs=1.5 * DT)


def test_a_force_still_below_fd_is_no_overshoot_but_a_deviation():
    ts = series(1.0, lambda t: 0.2 * FD)                     # never converged
    m = step_metrics(ts, 0.65)
    assert m['overshoot_percent'][:2] == [0.0, 0.0]
    assert m['peak_deviation_percent'][:2] == pytest.approx([80.0, 80.0])
    assert m['settling_time'] == math.inf


def test_settling_zero_when_the_force_never_leaves_the_band():
    ts = series(1.0, lambda t: FD * 1.04)
    m = step_metrics(ts, 0.65)
    assert m['settling_time'] == 0.0 and m['overshoot_percent'][:2] == pytest.approx([4.0, 4.0])


def test_scenario_metrics_step_reports_the_pre_step_error():
    ts = series(1.0, lambda t: np.zeros(3) if t < 0.48 else FD + (0.5 * FD if t >= 0.65 else 0.0))
    m = scenario_metrics('step', ts, t_step=0.65)
    assert m['mean_error_norm'] == 0.0                      # 0.58..0.65 s, before the step
    assert m['overshoot_percent'][:2] == pytest.approx([50.0, 50.0])
    with pytest.raises(ValueError):
        scenario_metrics('bogus', ts)


def test_free_space_errors_at_0_5_and_0_6_s():
    ts = TimeSeries(801)
    for i in range(801):
        t = i * DT
        ts.set_row(i, k=i, t=t, theta_d=[0.0, -0.17, -1.25, 0.0],
                   theta_e=[0.0, -0.17 + 0.02 * math.exp(-t / 0.1), -1.25, 0.0])
    m = free_space_metrics(ts)
    assert m['joint_error_at_0.5s'][1] == pytest.approx(0.02 * math.exp(-5))
    assert m['max_joint_error_at_0.6s'] == pytest.approx(0.02 * math.exp(-6))
    assert m['joint_error_final'][0] == 0.0


def test_fingertip_stiffness_at_the_contact_pose_is_docs_model_md():
    k = fingertip_stiffness([0.0, -0.17, -1.25], 1e5, [-3.0, 6.0, 0.0], 10000.0)
    assert k['along_normal'] == pytest.approx(1911.6, abs=0.5)    # docs/model.md: 1,912 N/m
    assert k['in_series'] == pytest.approx(1605.0, abs=1.0)       # docs/model.md: 1,605 N/m
    kx = np.array(k['K_x'])
    assert kx == pytest.approx(np.array([[2232, -575, 0], [-575, 1549, 0], [0, 0, 5048]]), abs=1.0)
    # linear in the tendon stiffness; 4 joint values (θ4 ignored, coupled by Eq. 17) accepted
    k2 = fingertip_stiffness([0.0, -0.17, -1.25, -0.6], 2e5, [-3.0, 6.0, 0.0])
    assert k2['along_normal'] == pytest.approx(2 * k['along_normal'])
    assert 'in_series' not in k2


def test_markdown_table_has_a_column_per_variant_and_goal_marks():
    ok = {'kind': 'step', 'overshoot_percent': [25.0, 10.0, float('nan')], 'settling_time': 0.013,
          'mean_error_norm': 0.005, 'peak_deviation_percent': [25.0, 10.0, float('nan')]}
    slow = {'kind': 'step', 'overshoot_percent': [0.0, 0.0, float('nan')], 'settling_time': math.inf,
            'mean_error_norm': 5.9, 'peak_deviation_percent': [77.0, 81.0, float('nan')]}
    md = report.markdown_table({'surface_step': {'adaptive': ok, 'adaptive_paper': slow}})
    lines = md.splitlines()
    assert '| metric | paper | goal | adaptive | adaptive_paper |' in lines
    row = next(x for x in lines if x.startswith('| overshoot'))
    assert '25, 10 ✓' in row and '| 0, 0 |' in row           # not applicable: not converged
    row = next(x for x in lines if x.startswith('| settling'))
    assert '0.013 ✓' in row and 'not settled ✗' in row
    assert report.goal_checks('step', slow)['overshoot_percent'] is None
    md = report.markdown_table({'contact_10k': {'a': {'kind': 'contact', 'error': 'diverged'}}})
    assert '| mean \\|Fd - Fe\\| (N) | < 0.5 | < 0.5 (goal < 0.2) | run failed ✗ |' in md.splitlines()


def test_variants_are_overrides_of_the_controller_sections(tmp_path, monkeypatch):
    assert report.list_variants()[:5] == list(report.CONTROLLERS)
    assert report.variant_overrides('adaptive')['impedance_controller']['controller'] == 'adaptive'
    (tmp_path / 'plant.yaml').write_text('hand_sim_node: {tendons: {stiffness: 1.0}}\n')
    (tmp_path / 'mine.yaml').write_text('description: x\nimpedance_controller: {controller: jung}\n')
    monkeypatch.setattr(report, 'variants_dir', lambda: str(tmp_path))
    with pytest.raises(ConfigError, match='hand_sim_node'):
        report.variant_overrides('plant')
    with pytest.raises(ConfigError, match='no controller variant'):
        report.variant_overrides('nonexistent')
    assert report.variant_overrides('seraji') == {'impedance_controller': {'controller': 'seraji'}}
    assert report.variant_overrides('mine') == {'impedance_controller': {'controller': 'jung'}}
    assert report.list_variants() == ['mine', 'plant']
