"""Figure 5 and the reachability table: data, text and the thin entry point."""
import math

import numpy as np
import pytest

from robur_kinematics import DEFAULT_GEOMETRY, Geometry, reports
from robur_kinematics.__main__ import main
from robur_kinematics.table1 import REGIMES


def test_figure5_data_covers_a_beat_and_peaks_at_eq7():
    fig = reports.figure5()
    assert fig.alpha[0] == 0.0 and fig.alpha[-1] == pytest.approx(2 * math.pi)
    assert fig.theta.shape == (3, fig.alpha.size)
    np.testing.assert_allclose(fig.theta.max(axis=1), fig.amplitudes, atol=1e-12)
    np.testing.assert_allclose(fig.theta.min(axis=1), -fig.amplitudes, atol=1e-12)


def test_default_geometry_reproduces_figure5_within_2_5_degrees():
    """Tolerance: ±1° reading a 5°-gridded plot, plus the default's deliberate choice of
    b/a = 0.6 at the top of the figure's band (up to 2.1° high at ϕ = 0.75, see the
    package docstring), so 2.5°; the shape is checked tighter just below."""
    fig = reports.figure5()
    measured = np.degrees(fig.theta.max(axis=1))
    assert np.abs(measured - reports.FIGURE5_PAPER_DEG).max() < 2.5
    assert (measured >= reports.FIGURE5_PAPER_DEG).all()  # above the reading, by choice


def test_the_figure5_ratio_b_over_a_0_55_matches_the_reading_within_1_degree():
    fig = reports.figure5(Geometry(0.030, 0.0165, 0.050))
    measured = np.degrees(np.abs(fig.theta).max(axis=1))
    assert np.abs(measured - reports.FIGURE5_PAPER_DEG).max() < 1.0


def test_figure5_text_lists_each_phase():
    text = reports.format_figure5(reports.figure5())
    assert '0.75' in text and '24.14°' in text and '22°' in text


def test_every_table1_range_is_reachable_with_the_default_geometry():
    rows = reports.reachability()
    assert len(rows) == 2 * len(REGIMES)
    for row in rows:
        assert row.reachable
        assert DEFAULT_GEOMETRY.amplitude_for_phase(row.phi) == pytest.approx(
            row.mechanism_amplitude, abs=1e-12)
        assert row.crank_speed == pytest.approx({3.0: 6 * math.pi, 4.0: 8 * math.pi,
                                                 5.0: 10 * math.pi})
        # Constant α̇: u̇ = α̇ (1 ∓ Jα), so the swing is set by max|Jα| over the beat.
        alpha = np.linspace(0, 2 * math.pi, 100_001)
        j_max = np.abs(DEFAULT_GEOMETRY.jacobian(alpha, row.phi)[0]).max()
        for f, alpha_dot in row.crank_speed.items():
            assert row.motor_speed_peak[f] == pytest.approx(alpha_dot * (1 + j_max), rel=1e-4)
            assert row.motor_speed_min[f] == pytest.approx(alpha_dot * (1 - j_max), rel=1e-3)


def test_a_short_crank_cannot_fly_the_fast_dihedral():
    g = Geometry(0.030, 0.015, 0.040)  # reach asin(0.5) = 30° < 32.5°
    rows = {(r.regime, r.dof): r for r in reports.reachability(g)}
    fast = rows[('16-20 m/s', 'dihedral')]
    assert not fast.reachable and fast.phi is None and fast.motor_speed_peak == {}
    assert rows[('10-12 m/s', 'dihedral')].reachable
    text = reports.format_reachability(list(rows.values()), g)
    assert ' NO ' in text and 'reach 30.0°' in text


def test_differential_gears_ask_the_rear_mechanism_for_dihedral_plus_incidence():
    rows = reports.reachability(gear_mode='differential')
    fast = [r for r in rows if r.regime == '6-8 m/s' and r.dof == 'shoulder_incidence'][0]
    assert math.degrees(fast.mechanism_amplitude) == pytest.approx(25.0 + 15.0)
    assert not fast.reachable  # 40° > 36.9°: one more reason for the direct default


def test_entry_point_prints_the_table_and_draws_the_figure(tmp_path, capsys):
    assert main(['reach']) == 0
    assert 'shoulder_incidence' in capsys.readouterr().out
    path = tmp_path / 'fig5.png'
    assert main(['figure5', '-o', str(path)]) == 0
    assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    assert f'wrote {path}' in capsys.readouterr().out
