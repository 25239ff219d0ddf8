"""Placeholder for the hw_sim executable (issue 5 fills it)."""
import sys


def main(argv=None) -> int:
    print('hw_sim: not implemented yet (issue 5)', file=sys.stderr)
    return 1


if __name__ == '__main__':
    sys.exit(main())
