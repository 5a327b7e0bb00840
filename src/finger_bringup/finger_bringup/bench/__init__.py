"""Benchmarks of issue 7 (``python -m finger_bringup.bench``; see ``cli`` for the sections).

Modules: ``relays``/``sim_relay``/``relay_main`` (transport-only stand-ins of the nodes, the
baseline), ``sampler`` (CPU/RSS from /proc), ``logs`` (node logs and bag metadata),
``cases`` (embedded runner, IK), ``graph_cases`` (graph and relay runs, soak), ``soak``,
``render`` and ``markdown`` (BENCHMARKS.md), ``cli``.
"""
from .markdown import BEGIN, END, SOAK_BEGIN, SOAK_END, write_markdown

__all__ = ['BEGIN', 'END', 'SOAK_BEGIN', 'SOAK_END', 'write_markdown']
