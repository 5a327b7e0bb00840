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
            'bag_complete': bool(lost) and all(v == 0 for v in lost.values())}


def render_soak(soak: dict, machine: dict, command: str) -> str:
    g = soak['graph']
    s = g.get('stats') or {}
    sm = soak_summary(soak)
    L = [f'Measured {machine["date"]} with `{command}` on {machine["cores"]} cores; load average at start '
         f'{", ".join(f"{x:.2f}" for x in machine["load_average"])}. Realtime graph + recorder, '
         f'`contact_10k` for {soak["duration"]} s of wall time at real-time factor {soak["real_time_factor"]} '
         f'(wall period {(s.get("period_ns") or 0) / 1e6:.2f} ms), with {soak["hogs"]} other process(es) '
         'spinning a core each (`python -c "while True: pass"`), stopped by SIGINT (nodes first, then the '
         'recorder).', '']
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
          f'| CPU % (of one core) per process | ' + ', '.join(f'{n} {v}' for n, v in (c.get('process_cpu_pct') or {}).items())
          + f'; other processes {fmt(c.get("others_pct"))} |',
          f'| memory: no node grows > {SOAK_GROWTH_PCT:.0f} % | {"**yes**" if sm["memory_ok"] else "**no**"} '
          f'(largest node growth {fmt(sm["max_node_growth_pct"], 2)} %) |',
          f'| bag complete (every message published was recorded) | {"**yes**" if sm["bag_complete"] else "**no**"} '
          f'({sm["bag_lost"]} lost) |', '',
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
