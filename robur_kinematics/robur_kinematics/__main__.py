"""``python -m robur_kinematics figure5 -o fig5.png`` and ``python -m robur_kinematics reach``."""
import argparse

from robur_kinematics import reports


def main(argv=None):
    parser = argparse.ArgumentParser(prog='python -m robur_kinematics')
    commands = parser.add_subparsers(dest='command', required=True)
    fig5 = commands.add_parser('figure5', help="draw the paper's Figure 5 for the default geometry")
    fig5.add_argument('-o', '--output', default='fig5.png', help='image file (default fig5.png)')
    commands.add_parser('reach', help='Table 1 reachability for the default geometry')
    args = parser.parse_args(argv)
    if args.command == 'figure5':
        print(reports.format_figure5(reports.figure5()))
        print(f'wrote {reports.draw_figure5(args.output)}')
    else:
        print(reports.format_reachability(reports.reachability()))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
