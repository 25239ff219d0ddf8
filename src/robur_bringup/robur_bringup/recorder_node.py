"""Placeholder for the recorder executable (issue 6 fills it)."""
import sys


def main(argv=None) -> int:
    print('recorder: not implemented yet (issue 6)', file=sys.stderr)
    return 1


if __name__ == '__main__':
    sys.exit(main())
