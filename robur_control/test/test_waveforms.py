"""Waveforms: derivatives, periodicity, asymmetry, manoeuvre files and their errors."""
import math

import numpy as np
import pytest

from robur_kinematics import DEFAULT_GEOMETRY
from robur_control.waveforms import (Constant, FourierShape, Manoeuvre, ManoeuvreError, Periodic,
                                     PhaseClock, QuasiSinusoidShape, SinusoidShape, SplineShape,
                                     load_manoeuvre)

T = np.linspace(0.0, 1.0, 4001)


def numeric_derivatives(waveform, t, h=1e-5):
    y_m, y_0, y_p = (waveform.evaluate(t + d)[0] for d in (-h, 0.0, h))
    return (y_p - y_m) / (2 * h), (y_p - 2 * y_0 + y_m) / h ** 2


WAVEFORMS = {
    'quasi-sinusoid': Periodic(QuasiSinusoidShape(DEFAULT_GEOMETRY, (0.4, 0.1), (0.0, 0.02),
                                                  (0.0, 0.5), (1.0, 2.0)), PhaseClock(4.0)),
    'sinusoid': Periodic(SinusoidShape((0.4, 0.1), (0.05, 0.02), (0.0, 0.5)), PhaseClock(4.0)),
    'fourier': Periodic(FourierShape((0.0, 0.01), [[0.05, 0.02], [0.0, 0.01]],
                                     [[0.4, 0.08], [0.1, 0.0]]), PhaseClock(3.5)),
    'spline': Periodic(SplineShape([0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9],
                                   [[-0.4, -0.15, 0.2, 0.4, 0.25, -0.05, -0.32],
                                    [0.0, 0.05, 0.1, 0.05, 0.0, -0.05, -0.02]]),
                       PhaseClock(4.0, p0=0.1)),
    'ramped clock': Periodic(SinusoidShape((0.3, 0.0)),
                             PhaseClock(5.0, t0=0.2, p0=0.3, start_frequency=3.0, ramp_time=0.4)),
    'manoeuvre': Manoeuvre([0.0, 0.2, 0.5, 0.7], [[0.0, 0.3, -0.2, 0.1], [0.0, 0.0, 0.1, 0.0]],
                           t_start=0.1),
}


@pytest.mark.parametrize('name', WAVEFORMS)
def test_derivatives_match_finite_differences(name):
    waveform = WAVEFORMS[name]
    t = np.linspace(0.013, 0.97, 301)
    y, dy, ddy = waveform.evaluate(t)
    assert y.shape == dy.shape == ddy.shape == (2, t.size)
    num_dy, num_ddy = numeric_derivatives(waveform, t)
    assert np.abs(dy - num_dy).max() < 1e-5 * (1 + np.abs(dy).max())
    assert np.abs(ddy - num_ddy).max() < 1e-2 * (1 + np.abs(ddy).max())


def test_scalar_time_gives_one_value_per_dof():
    y, dy, ddy = WAVEFORMS['sinusoid'].evaluate(0.1)
    assert y.shape == (2,)


@pytest.mark.parametrize('name', ['quasi-sinusoid', 'sinusoid', 'fourier', 'spline'])
def test_periodic_waveforms_repeat_every_beat(name):
    waveform = WAVEFORMS[name]
    period = 1.0 / waveform.frequency_at(0.0)
    for a, b in zip(waveform.evaluate(T), waveform.evaluate(T + period)):
        assert np.abs(a - b).max() < 1e-9


def test_sinusoid_amplitude_offset_and_incidence_lag():
    y = WAVEFORMS['sinusoid'].evaluate(T)[0]
    assert (y[0].max() - y[0].min()) / 2 == pytest.approx(0.4, rel=1e-4)
    assert y[0].mean() == pytest.approx(0.05, abs=1e-3)
    # Incidence peaks 0.5 rad of phase after the dihedral.
    lag = (T[np.argmax(y[1][:1000])] - T[np.argmax(y[0][:1000])]) * 4.0 * 2 * math.pi
    assert lag == pytest.approx(0.5, abs=0.02)


@pytest.mark.parametrize('name', ['fourier', 'spline'])
def test_asymmetric_strokes(name):
    waveform = WAVEFORMS[name]
    period = 1.0 / waveform.frequency_at(0.0)
    t = np.linspace(0.0, period, 2001)[:-1]
    y = waveform.evaluate(t)[0][0]
    upstroke = ((t[np.argmax(y)] - t[np.argmin(y)]) % period) / period
    assert abs(upstroke - 0.5) > 0.05


def test_quasi_sinusoid_is_the_mechanism_at_constant_crank_rate():
    """eq (8): extremes ±A at cos α = 0, skewed (θ = 0 off the quarter points)."""
    g = DEFAULT_GEOMETRY
    shape = QuasiSinusoidShape(g, (0.4, 0.1), ratio=(1.0, 2.0))
    p = np.linspace(0.0, 1.0, 4001)[:-1]
    y = shape(p)[0]
    assert y[0].max() == pytest.approx(0.4, abs=1e-6) and y[0].min() == pytest.approx(-0.4, abs=1e-6)
    assert y[1].max() == pytest.approx(0.1, abs=1e-6)
    phi = g.phase_for_amplitude(0.4)
    assert y[0] == pytest.approx(g.theta(2 * math.pi * p + math.pi, phi))
    rising_zero = p[np.argmin(np.abs(y[0][:1000]))]
    assert abs(rising_zero) > 1e-3 or abs(y[0][0]) > 1e-3  # not a pure sine through 0 at p = 0


def test_quasi_sinusoid_point_by_point_is_the_geometrys_vector_pass():
    """The shape's (y, y', y'') (compiled where numba is) against ``Geometry.theta_jacobian`` and
    ``Geometry.hessian`` on whole arrays, as the shape computed them before."""
    g = DEFAULT_GEOMETRY
    shape = QuasiSinusoidShape(g, (0.35, 0.1), (0.01, -0.02), (0.0, 1.5), (1.0, 2.0))
    p = np.linspace(-1.0, 3.0, 997)
    alpha = 2 * math.pi * p[None, :] - shape.lag + math.pi
    phi = np.broadcast_to(shape.phi, alpha.shape)
    theta, j_alpha, _ = g.theta_jacobian(alpha, phi)
    theta_aa = g.hessian(alpha, phi)[0]
    expected = (shape.offset + shape.ratio * theta, 2 * math.pi * shape.ratio * j_alpha,
                (2 * math.pi) ** 2 * shape.ratio * theta_aa)
    for got, want in zip(shape(p), expected):
        assert np.abs(got - want).max() <= 1e-12 * max(1.0, np.abs(want).max())


def test_spline_passes_through_its_waypoints():
    shape = SplineShape([0.0, 0.3, 0.5, 0.8], [[0.0, 0.4, 0.0, -0.4], [1.0, 2.0, 3.0, 4.0]])
    y = shape(np.array([0.0, 0.3, 0.5, 0.8, 1.3]))[0]
    assert y[0] == pytest.approx([0.0, 0.4, 0.0, -0.4, 0.4])


def test_manoeuvre_holds_or_loops_continuously():
    times, values = [0.0, 0.3, 0.6], [[0.0, 0.2, 0.0], [0.0, -0.1, 0.0]]
    held = Manoeuvre(times, [[0.0, 0.2, 0.1], [0.0, -0.1, 0.05]])
    y, dy, _ = held.evaluate(np.array([0.6, 0.7, 5.0]))
    assert y[0] == pytest.approx([0.1, 0.1, 0.1]) and np.abs(dy).max() < 1e-12
    looped = Manoeuvre(times, values, loop=True)
    a, b = looped.evaluate(np.array([0.6 - 1e-7, 0.6 + 1e-7]))[:2]
    assert np.abs(a[:, 0] - a[:, 1]).max() < 1e-6 and np.abs(b).max() < 1e-5
    assert looped.evaluate(0.9)[0] == pytest.approx(looped.evaluate(0.3)[0])


def test_constant_is_at_rest():
    y, dy, ddy = Constant((0.1, -0.2)).evaluate(np.zeros(3))
    assert y[:, 0] == pytest.approx([0.1, -0.2]) and not dy.any() and not ddy.any()


def test_manoeuvre_files_csv_and_yaml(tmp_path):
    csv_file = tmp_path / 'm.csv'
    csv_file.write_text('time,dihedral_deg,shoulder_incidence_deg\n0,0,0\n0.5,20,5\n1.0,0,0\n')
    times, values, loop = load_manoeuvre(csv_file)
    assert times.tolist() == [0.0, 0.5, 1.0] and not loop
    assert values[0, 1] == pytest.approx(math.radians(20.0))
    yaml_file = tmp_path / 'm.yaml'
    yaml_file.write_text('loop: true\ntime: [0, 0.5, 1.0]\ndihedral: [0, 0.3, 0]\n'
                         'shoulder_incidence: [0, 0.1, 0]\n')
    times, values, loop = load_manoeuvre(yaml_file)
    assert loop and values[1, 1] == pytest.approx(0.1)


@pytest.mark.parametrize('name, text, message', [
    ('a.csv', 'time,dihedral\n0,0\n1,0\n', r"missing column\(s\) \['shoulder_incidence'\]"),
    ('a.csv', 'time,dihedral,shoulder_incidence\n0,0,0\n0,1,0\n', 'increase strictly; sample 1'),
    ('a.csv', 'time,dihedral,shoulder_incidence\n0,0,0\n1,x,0\n', 'dihedral has a value that'),
    ('a.csv', 'time,dihedral,shoulder_incidence\n0,0,0\n1,nan,0\n', 'NaN or infinite'),
    ('a.csv', 'time,dihedral,shoulder_incidence\n0,0,0\n', 'at least 2 samples'),
    ('a.csv', 'time,dihedral,shoulder_incidence\n0,0,0\n1,0\n', 'row 3 has 2 fields'),
    ('a.csv', 'time,wing,dihedral,shoulder_incidence\n0,0,0,0\n1,0,0,0\n', "unknown column"),
    ('a.csv', '', 'is empty'),
    ('a.yaml', 'loop: true\ntime: [0, 1]\ndihedral: [0, 0.2]\nshoulder_incidence: [0, 0]\n',
     'must end at the angles it starts from'),
    ('a.yaml', '[1, 2]\n', 'must be a YAML mapping'),
    ('a.yaml', 'time: [0, 1]\ndihedral: [0, 1]\ndihedral_deg: [0, 1]\nshoulder_incidence: [0, 0]\n',
     'given twice'),
    ('a.yaml', 'time: [0, 1\n', 'not valid YAML'),
    ('a.txt', 'time\n', 'must end in .csv'),
])
def test_manoeuvre_file_errors_are_clear(tmp_path, name, text, message):
    path = tmp_path / name
    path.write_text(text)
    with pytest.raises(ManoeuvreError, match=message) as info:
        load_manoeuvre(path)
    assert str(path) in str(info.value)


def test_missing_manoeuvre_file(tmp_path):
    with pytest.raises(ManoeuvreError, match='cannot be read'):
        load_manoeuvre(tmp_path / 'nope.csv')
