"""Results of a sweep as they finish: one JSON object per line in ``results.jsonl``.

Each finished point is appended and flushed to disk (``os.fsync``) before the next one is
taken, so a killed sweep loses no finished point. On open, a torn last line (a write
interrupted by the kill) is cut off, and the ids already present are skipped by a rerun.
"""
from __future__ import annotations

import json
import os


def canonical(rec: dict) -> str:
    """The record as one line of JSON (sorted keys; floats round-trip exactly, NaN/inf allowed)."""
    return json.dumps(rec, sort_keys=True, allow_nan=True)


class ResultStore:
    def __init__(self, path: str):
        self.path = path
        self.records: dict[str, dict] = {}
        os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
        if os.path.exists(path):
            self._load()
        self._fh = open(path, 'a', encoding='utf-8')

    def _load(self):
        with open(self.path, 'rb') as fh:
            data = fh.read()
        good = data[:data.rfind(b'\n') + 1]   # a torn last line is dropped
        if len(good) != len(data):
            with open(self.path, 'wb') as fh:
                fh.write(good)
        for line in good.decode('utf-8').splitlines():
            if not line.strip():
                continue
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(rec, dict) and 'id' in rec:
                self.records[rec['id']] = rec

    def __contains__(self, pid: str) -> bool:
        return pid in self.records

    def add(self, rec: dict) -> None:
        self._fh.write(canonical(rec) + '\n')
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self.records[rec['id']] = rec

    def close(self) -> None:
        self._fh.close()
