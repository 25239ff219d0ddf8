"""Print every benchmark row recorded in ROBUR_BENCH_OUT as one table (run by make bench)."""
import json
import os
import sys

from benchlib import HEADER, format_table, machine


def main(path):
    rows = []
    with open(path) as f:
        for line in f:
            record = json.loads(line)
            rows.append((record['section'], *record['row']))
    print(f'\n== robur benchmark table ({machine()})')
    print(format_table(rows, header=('section', *HEADER)))


if __name__ == '__main__':
    main(sys.argv[1] if len(sys.argv) > 1 else os.environ['ROBUR_BENCH_OUT'])
