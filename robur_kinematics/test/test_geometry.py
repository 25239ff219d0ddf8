"""Geometry: immutable, validated, with a computed workspace limit."""
import dataclasses
import math

import numpy as np
import pytest

from robur_kinematics import DEFAULT_GEOMETRY, Geometry


def test_fields_are_metres_and_frozen():
    g = Geometry(0.03, 0.018, 0.05)
    assert (g.a, g.b, g.L) == (0.03, 0.018, 0.05)
    assert g == DEFAULT_GEOMETRY
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.a = 0.04


@pytest.mark.parametrize('a, b, L, message', [
    (0.0, 0.018, 0.05, r'finite and positive .*a=0\.0'),
    (0.03, -0.018, 0.05, r'finite and positive .*b=-0\.018'),
    (0.03, 0.018, math.inf, r'finite and positive .*L=inf'),
    (0.03, 0.018, math.nan, r'finite and positive'),
    (0.03, 0.03, 0.08, r'needs b < a .*b = 0\.03 m, a = 0\.03 m'),
    (0.03, 0.04, 0.1, r'needs b < a'),
    (0.03, 0.018, 0.025, r'needs L > √2·b .*L = 0\.025 m, √2·b = 0\.0254558 m'),
    (0.03, 0.018, 0.027, r'cover \|ϕ\| ≤ 45°, but the monotonic condition fails at '
                         r'\|ϕ\| = 42\.\d\d° .*L/b = 1\.500'),
])
def test_invalid_geometry_names_the_condition_and_the_numbers(a, b, L, message):
    with pytest.raises(ValueError, match=message):
        Geometry(a, b, L)


def test_default_workspace_is_the_whole_half_phase_domain():
    assert DEFAULT_GEOMETRY.phi_max == pytest.approx(math.pi / 2, abs=1e-12)
    assert DEFAULT_GEOMETRY.phi_max_limited_by == 'domain'
    # Reachable amplitude follows from eq (7) at the limit: asin(b/a).
    assert DEFAULT_GEOMETRY.theta_reach == pytest.approx(math.asin(0.6), abs=1e-12)


@pytest.mark.parametrize('ratio', [1.56, 1.6, 1.8])
def test_phi_max_is_where_a_margin_first_vanishes_on_a_dense_grid(ratio):
    """Independent check: 200,001 crank angles, both signs of ϕ, just inside and outside."""
    g = Geometry(0.03, 0.018, 0.018 * ratio)
    assert g.phi_max_limited_by == 'monotonic'
    alpha = np.linspace(0.0, 2.0 * math.pi, 200_001)

    def worst(phi):
        with np.errstate(invalid='ignore'):
            return min(np.nanmin(np.where(np.isnan(m), -1.0, m))
                       for sign in (1.0, -1.0) for m in g.margins(alpha, sign * phi))

    assert worst(g.phi_max - 1e-6) > 0.0
    assert worst(g.phi_max + 1e-4) < 0.0


def test_root_limit_binds_at_l_equal_2b():
    g = Geometry(0.03, 0.018, 0.036)
    assert g.phi_max == pytest.approx(math.pi / 2, abs=1e-6)
    assert 'root' in g.phi_max_limited_by


def test_check_returns_margins_inside_and_names_the_condition_outside():
    g = Geometry(0.03, 0.018, 0.03)
    margins = g.check(np.linspace(0, 6, 7), 0.5)
    assert all((np.asarray(m) > 0).all() for m in margins)
    with pytest.raises(ValueError, match=r'\|ϕ\| = 1\.2 rad exceeds the workspace limit ϕmax'):
        g.check(0.0, [0.1, -1.2])


def test_margins_match_their_definitions(rng):
    g = DEFAULT_GEOMETRY
    alpha, phi = rng.uniform(0, 6.3, 1000), rng.uniform(-1.5, 1.5, 1000)
    root, reach, monotonic = g.margins(alpha, phi)
    np.testing.assert_allclose(root, g.L - 2 * g.b * np.abs(np.cos(alpha) * np.sin(phi)))
    np.testing.assert_allclose(reach, 2 * g.a - np.abs(g.L - g.lambda_(alpha, phi)))
    np.testing.assert_allclose(monotonic, 1 + g.jacobian(alpha, phi)[1])
    # For b < a and L > 2b every margin has a floor: the reach one is 2(a − b|sin ϕ|).
    assert (reach >= 2 * (g.a - g.b * np.abs(np.sin(phi))) - 1e-15).all()


def test_default_margin_floors_over_the_whole_domain():
    """The floors the package docstring quotes: L − 2b, 2(a − b), 1 − b/a."""
    g = DEFAULT_GEOMETRY
    alpha = np.linspace(0.0, 2.0 * math.pi, 4001)[:, None]
    phi = np.linspace(-math.pi / 2, math.pi / 2, 1001)[None, :]
    root, reach, monotonic = (float(np.min(m)) for m in g.margins(alpha, phi))
    assert root == pytest.approx(g.L - 2 * g.b, abs=1e-15)
    assert reach == pytest.approx(2 * (g.a - g.b), abs=1e-15)
    assert monotonic == pytest.approx(1 - g.b / g.a, abs=1e-12)
