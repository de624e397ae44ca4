"""Run every benchmark in bench/ (``bench_*.py``), one after the other, and print their reports.

Usage: ``source env.sh && python bench/run_all.py [name ...]``, e.g. ``python bench/run_all.py
sweep vision``. Each benchmark measures its target and its reference side by side in
the same run and reports the ratio; absolute times on shared machines are noise.
"""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

BENCH_DIR = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    scripts = sorted(BENCH_DIR.glob('bench_*.py'))
    if argv:
        scripts = [s for s in scripts if any(name in s.stem for name in argv)]
        if not scripts:
            print(f'no benchmark matches {argv}; have: '
                  f'{", ".join(s.stem for s in sorted(BENCH_DIR.glob("bench_*.py")))}',
                  file=sys.stderr)
            return 2
    failures = 0
    for script in scripts:
        print(f'\n=== {script.stem} ===', flush=True)
        start = time.monotonic()
        code = subprocess.call([sys.executable, str(script)])
        print(f'--- {script.stem}: exit {code}, {time.monotonic() - start:.0f} s', flush=True)
        failures += code != 0
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
