#!/usr/bin/env python3
"""Point the ROS wheels' exported CMake files at this interpreter.

The ros-jazzy-* wheels were built on a manylinux image: their
``export_*__rosidl_generator_pyExport.cmake`` files name that machine's
``/opt/python/cp311-cp311`` Python include dir and numpy include dir, so any
interface package that links the generated Python type support fails to
configure.  This rewrites the INTERFACE_INCLUDE_DIRECTORIES line to this
interpreter's include dir and numpy's ``get_include()``.  Idempotent: it
rewrites whatever paths are there, so it can run after every (re)install.
"""
import pathlib
import re
import sys
import sysconfig

import numpy

LINE = re.compile(r'(INTERFACE_INCLUDE_DIRECTORIES\s+")[^"]*(")')


def fix(prefix: pathlib.Path) -> int:
    include = f"{sysconfig.get_paths()['include']};{numpy.get_include()}"
    changed = 0
    for path in sorted(prefix.glob('share/*/cmake/export_*__rosidl_generator_pyExport.cmake')):
        text = path.read_text()
        new = LINE.sub(lambda m: m.group(1) + include + m.group(2), text)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


def main() -> int:
    prefix = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix)
    files = list(prefix.glob('share/*/cmake/export_*__rosidl_generator_pyExport.cmake'))
    if not files:
        print(f'fix_cmake_exports: no rosidl Python exports under {prefix}/share', file=sys.stderr)
        return 1
    print(f'fix_cmake_exports: {fix(prefix)} of {len(files)} export files rewritten')
    return 0


if __name__ == '__main__':
    sys.exit(main())
