"""CPU and RSS of the graph's processes and the machine's load, sampled from /proc while a run goes."""
from __future__ import annotations

import os
import platform
import threading
import time

import mujoco
import numpy

_TICK = os.sysconf('SC_CLK_TCK')


def machine_info() -> dict:
    model = ''
    try:
        with open('/proc/cpuinfo', encoding='utf-8') as fh:
            for line in fh:
                if line.startswith('model name'):
                    model = line.split(':', 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        usable = os.cpu_count()
    return {'cores': os.cpu_count(), 'usable_cores': usable, 'cpu': model,
            'python': platform.python_version(), 'mujoco': mujoco.__version__,
            'numpy': numpy.__version__, 'load_average': os.getloadavg(),
            'date': time.strftime('%Y-%m-%d %H:%M:%S')}


def _machine_busy():
    with open('/proc/stat', encoding='utf-8') as fh:
        v = [int(x) for x in fh.readline().split()[1:]]
    idle = v[3] + v[4]
    return sum(v) - idle, sum(v)


def _proc_sample(pid: int):
    """(cpu seconds, rss MB, hwm MB) of a process, None once it is gone."""
    try:
        with open(f'/proc/{pid}/stat', encoding='utf-8') as fh:
            s = fh.read()
        f = s[s.rindex(')') + 2:].split()
        cpu = (int(f[11]) + int(f[12])) / _TICK
        rss = hwm = 0.0
        with open(f'/proc/{pid}/status', encoding='utf-8') as fh:
            for line in fh:
                if line.startswith('VmRSS:'):
                    rss = int(line.split()[1]) / 1024.0
                elif line.startswith('VmHWM:'):
                    hwm = int(line.split()[1]) / 1024.0
        return cpu, rss, hwm
    except (OSError, ValueError, IndexError):
        return None


class Sampler(threading.Thread):
    """Samples CPU time and RSS of named processes and the machine's load every ``period`` s."""

    def __init__(self, pids: dict[str, int], period: float = 0.25):
        super().__init__(daemon=True)
        self.pids, self.period = dict(pids), period
        self.samples: list[tuple[float, tuple, dict]] = []
        self._halt = threading.Event()

    def run(self):
        while not self._halt.is_set():
            t = time.time()
            pids = dict(self.pids)
            self.samples.append((t, _machine_busy(), {n: _proc_sample(p) for n, p in pids.items()}))
            self._halt.wait(self.period)

    def stop(self):
        self._halt.set()
        self.join(2.0)

    def _at(self, t):
        return min(self.samples, key=lambda s: abs(s[0] - t))

    def window(self, t0: float, t1: float) -> dict:
        """CPU share (% of one core) per process and of the whole machine over [t0, t1]."""
        a, b = self._at(t0), self._at(t1)
        wall = max(b[0] - a[0], 1e-9)
        cores = os.cpu_count() or 1
        out = {'wall_s': round(wall, 2),
               'machine_busy_pct': round(100.0 * cores * (b[1][0] - a[1][0]) / max(b[1][1] - a[1][1], 1), 1)}
        procs = {}
        for name in self.pids:
            pa, pb = a[2].get(name), b[2].get(name)
            if pa and pb:
                procs[name] = round(100.0 * (pb[0] - pa[0]) / wall, 1)
        out['process_cpu_pct'] = procs
        out['ours_pct'] = round(sum(procs.values()), 1)
        out['others_pct'] = round(max(0.0, out['machine_busy_pct'] - out['ours_pct']), 1)
        return out

    def memory(self, t0: float, t1: float) -> dict:
        """Peak RSS (MB, VmHWM) over the run and RSS growth over the second half of [t0, t1]."""
        mid = 0.5 * (t0 + t1)
        out = {}
        for name in self.pids:
            series = [(t, v[name]) for t, _, v in self.samples if v.get(name)]
            if not series:
                continue
            peak = max(s[2] for _, s in series)
            inside = [(t, s[1]) for t, s in series if t0 <= t <= t1]
            if len(inside) >= 4:
                at_mid = min(inside, key=lambda x: abs(x[0] - mid))[1]
                at_end = inside[-1][1]
                second = [r for t, r in inside if t >= mid]
                out[name] = {'peak_rss_mb': round(peak, 1), 'rss_mid_mb': round(at_mid, 1),
                             'rss_end_mb': round(at_end, 1),
                             'growth_second_half_mb': round(at_end - at_mid, 2),
                             'max_second_half_mb': round(max(second), 1)}
            else:
                out[name] = {'peak_rss_mb': round(peak, 1)}
        return out


    def rss_points(self, t0: float, t1: float) -> dict:
        """RSS (MB) of each process at the start, middle and end of [t0, t1], its maximum
        inside, and the growth start -> end in MB and in % of the start."""
        out = {}
        for name in self.pids:
            inside = [(t, v[name][1]) for t, _, v in self.samples if v.get(name) and t0 <= t <= t1]
            if len(inside) < 3:
                continue
            mid = 0.5 * (t0 + t1)
            start, end = inside[0][1], inside[-1][1]
            at_mid = min(inside, key=lambda x: abs(x[0] - mid))[1]
            out[name] = {'rss_start_mb': round(start, 1), 'rss_mid_mb': round(at_mid, 1),
                         'rss_end_mb': round(end, 1), 'rss_max_mb': round(max(r for _, r in inside), 1),
                         'growth_mb': round(end - start, 2),
                         'growth_pct': round(100.0 * (end - start) / start, 2) if start else None,
                         'samples': len(inside)}
        return out
