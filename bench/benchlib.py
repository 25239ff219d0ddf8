"""Shared output of the benchmarks: one table per script, collected into one table by make bench.

A row is (measure, value, baseline, baseline value, ratio, target), all already
formatted as text: every figure and its baseline are measured in the same run.
When ``ROBUR_BENCH_OUT`` names a file, each row is appended to it as a JSON line
so ``bench/summary.py`` can print the whole suite as one table.
"""
import json
import os
import platform

HEADER = ('measure', 'value', 'baseline', 'baseline value', 'ratio', 'target')


def format_table(rows, header=HEADER):
    rows = [tuple(str(c) for c in r) for r in rows]
    widths = [max(len(r[i]) for r in (header, *rows)) for i in range(len(header))]
    return '\n'.join('  '.join(c.ljust(w) for c, w in zip(r, widths)).rstrip()
                     for r in (header, *rows))


def report(section, rows):
    """Print ``rows`` as a table and record them for the suite summary."""
    print(format_table(rows))
    out = os.environ.get('ROBUR_BENCH_OUT')
    if out:
        with open(out, 'a') as f:
            for row in rows:
                f.write(json.dumps({'section': section, 'row': [str(c) for c in row]}) + '\n')


def machine():
    """One line naming the machine the figures came from."""
    cpu = platform.processor() or platform.machine()
    try:
        with open('/proc/cpuinfo') as f:
            cpu = next(line.split(':', 1)[1].strip() for line in f if line.startswith('model name'))
    except (OSError, StopIteration):
        pass
    return f'{os.cpu_count()} cores, {cpu}, Python {platform.python_version()}, {platform.system()}'
