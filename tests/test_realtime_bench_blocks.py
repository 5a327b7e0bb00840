"""The bench writes its generated blocks into BENCHMARKS.md between their own markers: the
``bench:`` block (make bench) and the ``soak:`` block (--sections soak) replace only
themselves, and the hand-written text around them stays."""
from finger_bringup.bench import BEGIN, END, SOAK_BEGIN, SOAK_END, write_markdown


def test_bench_and_soak_blocks_replace_only_themselves(tmp_path):
    md = tmp_path / 'BENCHMARKS.md'
    md.write_text(f'# Benchmarks\n\nintro\n\n{BEGIN}\nold bench\n{END}\n\n## Where the time goes\n\nnotes\n')
    write_markdown(str(md), 'soak 1', SOAK_BEGIN, SOAK_END)
    text = md.read_text()
    assert text.index(END) < text.index('## Soak (issue 8)') < text.index(SOAK_BEGIN) < text.index('## Where')
    assert 'old bench' in text and f'{SOAK_BEGIN}\nsoak 1\n{SOAK_END}' in text
    write_markdown(str(md), 'new bench')
    text = md.read_text()
    assert 'old bench' not in text and f'{BEGIN}\nnew bench\n{END}' in text and 'soak 1' in text
    write_markdown(str(md), 'soak 2', SOAK_BEGIN, SOAK_END)
    text = md.read_text()
    assert 'soak 1' not in text and 'soak 2' in text and 'new bench' in text
    assert text.count('## Soak (issue 8)') == 1 and text.count(SOAK_BEGIN) == 1
    assert text.startswith('# Benchmarks\n\nintro\n\n') and text.endswith('## Where the time goes\n\nnotes\n')


def _bag_with_gap(path, topics):
    import json

    import yaml
    path.mkdir()
    gap = {'after': 'bag_0.mcap', 'before': 'bag_1.mcap', 'start_ns': 400_000_000, 'end_ns': 501_000_000,
           'topics': topics}
    (path / 'metadata.yaml').write_text(yaml.safe_dump({'rosbag2_bagfile_information': {
        'relative_file_paths': ['bag_0.mcap', 'bag_1.mcap'], 'custom_data': {'gaps': json.dumps([gap])}}}))
    return str(path)


def test_soak_with_a_recorder_kill_reports_the_gap_and_what_was_lost_outside_it(tmp_path):
    """The soak's recorder-kill figures (issue 14) from the gap the bag's metadata reports: a
    topic missing exactly the steps inside its gap lost nothing outside it; one more is lost."""
    from finger_bringup.bench.logs import bag_gaps, lost_outside_gaps
    from finger_bringup.bench.soak import render_soak, soak_summary
    bag = _bag_with_gap(tmp_path / 'bag', {'/clock': [400_000_000, 501_000_000],
                                           '/joint_states': [400_000_000, 501_000_000]})
    gaps = bag_gaps(bag)
    assert [g['before'] for g in gaps] == ['bag_1.mcap']
    assert bag_gaps(str(tmp_path / 'nothing')) == []
    outside = lost_outside_gaps({'/clock': 100, '/joint_states': 101, '/tendon_commands': 0}, gaps, 1_000_000)
    assert outside == {'/clock': {'missing': 100, 'gap_steps': 100, 'lost_outside': 0},
                       '/joint_states': {'missing': 101, 'gap_steps': 100, 'lost_outside': 1},
                       '/tendon_commands': {'missing': 0, 'gap_steps': 100, 'lost_outside': 0}}
    # a topic the record does not list: the whole gap (start_ns..end_ns) may be missing on it
    narrow = [dict(gaps[0], topics={'/clock': [450_000_000, 461_000_000]})]
    assert lost_outside_gaps({'/clock': 12, '/tf': 100}, narrow, 1_000_000) == {
        '/clock': {'missing': 12, 'gap_steps': 10, 'lost_outside': 2},
        '/tf': {'missing': 100, 'gap_steps': 100, 'lost_outside': 0}}
    stats = {'steps': 1000, 'periods': 1000, 'missed_periods': 0, 'missed_fraction': 0.0}
    graph = {'exit': 0, 'stats': stats, 'recorded': {}, 'lost_before_recorder': {'/clock': 100},
             'gaps': gaps, 'lost_outside_gaps': {'/clock': outside['/clock']},
             'recorder_kill': {'requested_after_s': 0.4, 'killed': {'after_s': 0.4, 'pid': 11, 'epoch': 1.0},
                               'restarts': [{'pid': 12, 'epoch': 1.5}], 'restart_delay_s': 0.5}}
    soak = {'graph': graph, 'duration': 1.0, 'real_time_factor': 1.0, 'hogs': 1, 'kill_recorder_at': 0.4}
    machine = {'date': 'today', 'cores': 2, 'load_average': (1.0, 1.0, 1.0)}
    sm = soak_summary(soak)
    assert sm['recorder_killed'] and sm['recorder_restarted'] and sm['gap_ms'] == [101.0]
    assert sm['lost_outside_gaps'] == 0 and sm['complete_outside_gaps'] and not sm['bag_complete']
    md = render_soak(soak, machine, 'bench')
    assert '**0 lost outside the gap**' in md and '| `/clock` | 100 | 100 | 0 |' in md
    assert '`bag_0.mcap` | `bag_1.mcap` | 0.400 / 0.501 | 101.0 |' in md
    graph['lost_outside_gaps'] = {t: outside[t] for t in ('/clock', '/joint_states')}
    assert soak_summary(soak)['lost_outside_gaps'] == 1
    assert '**not complete outside the gap**' in render_soak(soak, machine, 'bench')
