"""The soak's verdicts (memory growth per node, missed periods, bag completeness) and its Markdown block."""
from __future__ import annotations

from .render import fmt

SOAK_GROWTH_PCT = 10.0
_NODES = ('hand_sim_node', 'impedance_controller', 'ik_solver', 'tendon_controller')


def soak_summary(soak: dict) -> dict:
    """The soak's verdicts: memory growth per node, missed periods, bag completeness."""
    g = soak['graph']
    s = g.get('stats') or {}
    pts = g.get('rss_points') or {}
    growth = {n: pts[n]['growth_pct'] for n in _NODES if n in pts}
    lost = g.get('lost_before_recorder')
    return {'finished': g.get('exit') == 0 and bool(s),
            'max_node_growth_pct': max(growth.values()) if growth else None,
            'memory_ok': bool(growth) and len(growth) == len(_NODES) and max(growth.values()) <= SOAK_GROWTH_PCT,
            'missed_periods': s.get('missed_periods'), 'periods': s.get('periods'),
            'missed_fraction': s.get('missed_fraction'),
            'bag_lost': sum(max(0, v) for v in lost.values()) if lost else None,
            'bag_complete': bool(lost) and all(v == 0 for v in lost.values()),
            **recorder_kill_summary(g)}


def recorder_kill_summary(g: dict) -> dict:
    """With a recorder kill (issue 14): was it killed and restarted, the gaps the bag reports,
    and the messages lost outside them (total, and whether that is 0)."""
    if 'recorder_kill' not in g:
        return {}
    rk, gaps, outside = g['recorder_kill'], g.get('gaps') or [], g.get('lost_outside_gaps')
    total = sum(v['lost_outside'] for v in outside.values()) if outside else None
    return {'recorder_killed': bool(rk.get('killed')), 'recorder_restarted': bool(rk.get('restarts')),
            'gaps': len(gaps), 'gap_ms': [round((x['end_ns'] - x['start_ns']) / 1e6, 3) for x in gaps
                                          if x.get('start_ns') is not None and x.get('end_ns') is not None],
            'lost_outside_gaps': total,
            'complete_outside_gaps': bool(outside) and bool(gaps) and total == 0}


def render_recorder_kill(g: dict) -> list[str]:
    """Markdown lines: the kill, the restart, each gap the bag's metadata reports, and per
    topic the messages lost outside the gaps."""
    rk = g.get('recorder_kill')
    if rk is None:
        return []
    sm, k = recorder_kill_summary(g), rk.get('killed') or {}
    L = ['', f'Recorder SIGKILLed {fmt(k.get("after_s"), 2)} s into the loop (pid {k.get("pid")}, requested at '
         f'{rk["requested_after_s"]} s); restarted by the runner: {"yes" if sm["recorder_restarted"] else "**no**"}'
         + (f' (new pid {rk["restarts"][0]["pid"]}, {rk["restart_delay_s"]} s after the kill)' if rk['restarts'] else '')
         + f'; {sm["lost_outside_gaps"]} messages lost outside the gap(s): '
         + ('**0 lost outside the gap**' if sm['complete_outside_gaps'] else '**not complete outside the gap**') + '.',
         '', '| gap | after file | before file | sim time start / end (s) | width (ms) |',
         '| --- | --- | --- | --- | --- |']
    for i, x in enumerate(g.get('gaps') or []):
        s0, s1 = x.get('start_ns'), x.get('end_ns')
        L.append(f'| {i + 1} | `{x.get("after")}` | `{x.get("before")}` | '
                 f'{fmt(None if s0 is None else s0 / 1e9, 3)} / {fmt(None if s1 is None else s1 / 1e9, 3)} | '
                 f'{fmt(None if s0 is None or s1 is None else (s1 - s0) / 1e6, 1)} |')
    if not g.get('gaps'):
        L.append('| - | the bag\'s metadata reports no gap | | | |')
    L += ['', 'Per topic: missing from the bag (published minus recorded), steps inside the gap(s), lost outside '
          'the gap(s) (missing minus steps inside; a lower bound for a controller that skipped steps inside a gap):',
          '', '| topic | missing | steps inside the gap(s) | lost outside the gap(s) |', '| --- | --- | --- | --- |']
    for topic, v in sorted((g.get('lost_outside_gaps') or {}).items()):
        L.append(f'| `{topic}` | {v["missing"]} | {v["gap_steps"]} | {v["lost_outside"]} |')
    return L


def render_soak(soak: dict, machine: dict, command: str) -> str:
    g = soak['graph']
    s = g.get('stats') or {}
    sm = soak_summary(soak)
    L = [f'Measured {machine["date"]} with `{command}` on {machine["cores"]} cores; load average at start '
         f'{", ".join(f"{x:.2f}" for x in machine["load_average"])}. Realtime graph + recorder, '
         f'`contact_10k` for {soak["duration"]} s of wall time at real-time factor {soak["real_time_factor"]} '
         f'(wall period {(s.get("period_ns") or 0) / 1e6:.2f} ms), with {soak["hogs"]} other process(es) '
         'spinning a core each (`python -c "while True: pass"`), stopped by SIGINT (the simulator first, then '
         'the controllers, then the recorder)'
         + (f'; the recorder SIGKILLed {soak["kill_recorder_at"]} s into the loop and restarted by the runner '
            'into the next file of the same bag' if soak.get('kill_recorder_at') is not None else '') + '.', '']
    if not s:
        L.append(f'**The run failed** (exit {g.get("exit")}): {g.get("error", "")[-600:]}')
        return '\n'.join(L)
    la, lt = s.get('start_lateness') or {}, s.get('loop_latency') or {}
    c = g.get('cpu') or {}
    mf = sm['missed_fraction'] or 0.0
    L += ['| figure | value |', '| --- | --- |',
          f'| run | exit {g.get("exit")}, {s.get("steps")} steps in {s.get("wall_s")} s of wall time '
          f'({s.get("sim_s_per_wall_s")} sim s per wall s) |',
          f'| missed periods | {sm["missed_periods"]} of {(sm["periods"] or 0) + (sm["missed_periods"] or 0)} '
          f'({100 * mf:.2f} %) |',
          f'| start lateness p50 / p99 / max (ms) | {fmt(la.get("p50_ms"), 2)} / {fmt(la.get("p99_ms"), 2)} / '
          f'{fmt(la.get("max_ms"), 2)} |',
          f'| loop latency p50 / p99 / max (ms) | {fmt(lt.get("p50_ms"), 2)} / {fmt(lt.get("p99_ms"), 2)} / '
          f'{fmt(lt.get("max_ms"), 2)} |',
          f'| command watchdog trips (20 ms of sim time without a command) | {g.get("watchdog_trips")} |',
          f'| superseded commands | {s.get("superseded_commands")} |',
          '| CPU % (of one core) per process | ' + ', '.join(f'{n} {v}' for n, v in (c.get('process_cpu_pct') or {}).items())
          + f'; other processes {fmt(c.get("others_pct"))} |',
          f'| memory: no node grows > {SOAK_GROWTH_PCT:.0f} % | {"**yes**" if sm["memory_ok"] else "**no**"} '
          f'(largest node growth {fmt(sm["max_node_growth_pct"], 2)} %) |',
          f'| bag complete (every message published was recorded) | {"**yes**" if sm["bag_complete"] else "**no**"} '
          f'({sm["bag_lost"]} lost) |']
    if 'recorder_kill' in g:
        L.append(f'| recorder SIGKILLed and restarted: messages lost outside the gap | '
                 f'{"**0**" if sm["complete_outside_gaps"] else "**" + str(sm["lost_outside_gaps"]) + "**"} '
                 f'(gap {", ".join(f"{x} ms" for x in sm["gap_ms"]) or "not reported"}) |')
    L += render_recorder_kill(g)
    L += ['',
          'RSS per process (MB, sampled every second):', '',
          '| process | start | middle | end | max | growth (MB) | growth (%) | growth in the second half (MB) |',
          '| --- | --- | --- | --- | --- | --- | --- | --- |']
    for n, m in (g.get('rss_points') or {}).items():
        if n.startswith('hog'):
            continue
        L.append(f'| {n} | {m["rss_start_mb"]} | {m["rss_mid_mb"]} | {m["rss_end_mb"]} | {m["rss_max_mb"]} | '
                 f'{m["growth_mb"]} | {fmt(m["growth_pct"], 2)} | {round(m["rss_end_mb"] - m["rss_mid_mb"], 2)} |')
    if g.get('lost_before_recorder') is not None:
        L += ['', 'Bag: messages published per topic (by the node\'s own count) against those the recorder wrote:', '',
              '| topic | published | recorded | lost |', '| --- | --- | --- | --- |']
        for t, lost in sorted(g['lost_before_recorder'].items()):
            rec = g['recorded'].get(t, 0)
            L.append(f'| `{t}` | {rec + lost} | {rec} | {lost} |')
    if g.get('lost_in_loop'):
        L += ['', 'Steps lost inside the loop (inputs published minus steps the consumer completed; in realtime an '
              'overloaded controller computes only the newest step):', '']
        L += [f'- {k}: {v}' for k, v in g['lost_in_loop'].items()]
    return '\n'.join(L)


def log_soak(soak: dict, say) -> None:
    """One line per process (RSS) and one line of verdicts, as the soak finishes."""
    g, sm = soak['graph'], soak_summary(soak)
    for n, m in (g.get('rss_points') or {}).items():
        say(f'  {n}: RSS start {m["rss_start_mb"]} / mid {m["rss_mid_mb"]} / end {m["rss_end_mb"]} MB '
            f'(growth {m["growth_mb"]} MB = {m["growth_pct"]} %)')
    say(f'  missed periods {sm["missed_periods"]} of {(sm["periods"] or 0) + (sm["missed_periods"] or 0)}; '
        f'watchdog trips {g.get("watchdog_trips")}; bag complete: {sm["bag_complete"]} ({sm["bag_lost"]} lost); '
        f'no node grew > {SOAK_GROWTH_PCT:.0f} %: {sm["memory_ok"]}' + ('' if g.get('stats') else
                                                                        f'; FAILED: {g.get("error", "")[-300:]}'))
    if 'recorder_kill' in g:
        say(f'  recorder killed: {sm["recorder_killed"]}, restarted: {sm["recorder_restarted"]}; gaps {sm["gap_ms"]} ms; '
            f'lost outside the gap(s): {sm["lost_outside_gaps"]}')
