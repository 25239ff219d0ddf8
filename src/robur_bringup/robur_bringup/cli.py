"""Placeholder for the robur executable (issue 6 fills it)."""
import sys


def main(argv=None) -> int:
    print('robur: not implemented yet (issue 6)', file=sys.stderr)
    return 1


if __name__ == '__main__':
    sys.exit(main())
