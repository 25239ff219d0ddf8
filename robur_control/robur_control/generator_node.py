"""Placeholder for the trajectory_generator executable (issue 4 fills it)."""
import sys


def main(argv=None) -> int:
    print('trajectory_generator: not implemented yet (issue 4)', file=sys.stderr)
    return 1


if __name__ == '__main__':
    sys.exit(main())
