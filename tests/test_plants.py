"""Plant presets (config/plants/, issue #12 item 1): measured fingertip stiffness and taut tendons.

* each preset's fingertip stiffness along the contact normal, measured by the static push
  test of ``finger_bringup.plant_probe``, is within 5 % of the preset's ``documented_stiffness``
  (and the stiff preset makes the loop see >= 70 % of a 10 kN/m surface);
* ``compliant`` is the default plant: selecting it changes no parameter;
* in every paper scenario, on both presets, with the scenario's own controller, no tendon is
  ever slack or over-tensioned (the simulator's own per-step flags);
* an unknown preset is refused naming the key ``plant``.
"""
from __future__ import annotations

import pytest

from finger_bringup.embedded import run_embedded
from finger_bringup.plant_probe import free_modes, push_stiffness
from finger_bringup.plants import documented_stiffness, list_plants
from finger_bringup.scenario import list_scenarios, load_scenario
from finger_core.errors import ConfigError

PAPER = ('free_space', 'contact_10k', 'contact_80k', 'surface_step', 'moving_surface')


def test_both_presets_exist_and_every_paper_scenario_has_a_stiff_variant():
    assert {'compliant', 'stiff'} <= set(list_plants())
    assert set(PAPER) <= set(list_scenarios())
    for name in PAPER:
        assert load_scenario(f'stiff/{name}').raw['plant'] == 'stiff'


@pytest.mark.parametrize('plant', ['compliant', 'stiff'])
def test_push_test_measures_the_documented_stiffness(plant):
    measured = push_stiffness(plant)['along_normal']
    doc = documented_stiffness(plant)
    assert abs(measured / doc - 1) < 0.05, (plant, measured, doc)


def test_stiff_loop_sees_at_least_70_percent_of_the_10k_surface():
    kf = push_stiffness('stiff')['along_normal']
    loop = 1 / (1 / kf + 1 / 10000.0)
    assert loop / 10000.0 >= 0.70, loop
    # and the free modes moved up with sqrt(k) (27x stiffer tendons -> ~5.2x the frequency)
    f_c, f_s = free_modes('compliant')[0][0], free_modes('stiff')[0][0]
    assert 4.5 < f_s / f_c < 5.8, (f_c, f_s)


def test_compliant_preset_is_the_default_plant():
    for name in PAPER:
        assert load_scenario(name, {'plant': 'compliant'}).params == load_scenario(name).params


@pytest.mark.parametrize('plant', ['compliant', 'stiff'])
@pytest.mark.parametrize('name', PAPER)
def test_tendons_stay_taut_in_every_paper_scenario(name, plant):
    scenario = load_scenario(name if plant == 'compliant' else f'stiff/{name}')
    assert scenario.raw.get('plant', 'compliant') == plant
    flagged = []

    def watch(k, st, out):
        if st.slack.any() or st.overtension.any():
            flagged.append((k, st.tension.tolist()))

    ts = run_embedded(scenario, on_step=watch)
    assert not flagged, flagged[:3]
    assert ts.data['tension'].min() > 10.0


def test_unknown_preset_is_refused_naming_the_key():
    with pytest.raises(ConfigError) as exc:
        load_scenario('contact_10k', {'plant': 'granite'})
    assert 'plant' in str(exc.value) and 'granite' in str(exc.value)
