#!/usr/bin/env python3
"""Write constraints.txt: every distribution pip installed into the venv, pinned.

requirements.txt names what the workspace needs (pinned); constraints.txt pins the
whole resolved set beneath it, so a new machine installs exactly what was tested.
Run with the venv's python after changing requirements.txt. The ROS wheels also
carry packages' own egg-info (``rclpy==7.1.5`` and the like) that are not PyPI
distributions: only what pip itself installed is listed, less pip and setuptools.
"""
import importlib.metadata as metadata
import pathlib
import sys

HEADER = ('# Full pinned set resolved from requirements.txt; tools/setup_venv.sh installs with\n'
          '# -c constraints.txt. Regenerate: .venv/bin/python tools/freeze_constraints.py\n')


def pinned():
    for dist in metadata.distributions():
        installer = (dist.read_text('INSTALLER') or '').strip()
        name = dist.metadata['Name']
        if installer == 'pip' and name.lower() not in ('pip', 'setuptools'):
            yield f'{name}=={dist.version}'


def main() -> int:
    out = pathlib.Path(__file__).resolve().parents[1] / 'constraints.txt'
    out.write_text(HEADER + ''.join(f'{line}\n' for line in sorted(set(pinned()), key=str.lower)))
    print(f'wrote {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
