"""Shared test data: random valid geometries and random points inside their workspace."""
import sys

# pytest's importlib mode names this file robur_kinematics.test.conftest and, on
# the way, imports the ament package folder robur_kinematics/ as a namespace
# package of that name, which would shadow the real (installed) package.
if getattr(sys.modules.get('robur_kinematics'), '__file__', None) is None:
    sys.modules.pop('robur_kinematics', None)

import math  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from robur_kinematics import Geometry  # noqa: E402

# b/a and L/b spanning the valid designs (L/b ≥ 1.9 keeps the workspace ≥ 45° up to b/a = 0.95).
_GEOMETRIES = st.builds(
    lambda a, ratio_b, ratio_l: Geometry(a, a * ratio_b, a * ratio_b * ratio_l),
    st.floats(0.01, 0.1), st.floats(0.2, 0.9), st.floats(1.9, 4.0))


def _workspace_points(geometry, n, rng, inset=0.98):
    """n random (α, ϕ) with α over two turns and |ϕ| ≤ inset·ϕmax."""
    alpha = rng.uniform(-2.0 * math.pi, 2.0 * math.pi, n)
    phi = rng.uniform(-inset, inset, n) * geometry.phi_max
    return alpha, phi


# Session scope: hypothesis tests draw from these (st.data()); test modules of
# this folder cannot import each other under importlib mode.
@pytest.fixture(scope='session')
def geometries():
    """Hypothesis strategy of valid Geometry objects."""
    return _GEOMETRIES


@pytest.fixture(scope='session')
def workspace_points():
    return _workspace_points


@pytest.fixture
def rng():
    return np.random.default_rng(20260514)
