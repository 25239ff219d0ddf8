"""Cubic Hermite pieces and C² cubic splines (no scipy here), vectorised over time.

One evaluator serves both the waveform splines (slopes solved for C² continuity)
and the trajectory window (slopes = the velocities the window carries), so a
consumer's interpolation is consistent with the velocities it was given.
"""
import numpy as np


def hermite(x, knots, values, slopes):
    """(y, y', y'') of the piecewise cubic Hermite through (knots, values, slopes) at x.

    knots: (n,) increasing; values, slopes: (d, n); x: any shape. Outside the knot
    range the curve holds its end value (zero derivatives). Returns three arrays of
    shape (d,) + x.shape.
    """
    x = np.asarray(x, dtype=float)
    flat = np.clip(x.ravel(), knots[0], knots[-1])
    inside = flat == x.ravel()
    i = np.clip(np.searchsorted(knots, flat, side='right') - 1, 0, knots.size - 2)
    h = knots[i + 1] - knots[i]
    s = (flat - knots[i]) / h
    y0, y1 = values[:, i], values[:, i + 1]
    m0, m1 = slopes[:, i] * h, slopes[:, i + 1] * h
    s2, s3 = s * s, s * s * s
    y = ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0
         + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1)
    dy = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * m0
          + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * m1) / h
    ddy = ((12 * s - 6) * y0 + (6 * s - 4) * m0 + (-12 * s + 6) * y1 + (6 * s - 2) * m1) / (h * h)
    dy, ddy = dy * inside, ddy * inside
    shape = values.shape[:1] + x.shape
    return y.reshape(shape), dy.reshape(shape), ddy.reshape(shape)


def spline_slopes(knots, values, periodic=False, end_slopes=(0.0, 0.0)):
    """Knot slopes of the C² cubic spline: periodic (dense solve, for a few hundred
    waypoints at most), or clamped to ``end_slopes`` (tridiagonal, any length).

    Periodic: values[:, -1] must equal values[:, 0] (the caller checks), and the
    period is knots[-1] − knots[0]. Solves the slope equations
    m_{j-1}/h_{j-1} + 2 (1/h_{j-1} + 1/h_j) m_j + m_{j+1}/h_j
      = 3 ((y_j − y_{j-1})/h_{j-1}² + (y_{j+1} − y_j)/h_j²).
    """
    n = knots.size
    h = np.diff(knots)
    d = np.diff(values, axis=1) / h ** 2
    if periodic:
        m = n - 1  # unknowns: slopes at knots 0..n-2 (the last equals the first)
        a = np.zeros((m, m))
        rhs = np.zeros((values.shape[0], m))
        for j in range(m):
            hp, hn = h[j - 1], h[j]  # h[-1] wraps to the last interval
            a[j, (j - 1) % m] += 1.0 / hp
            a[j, j] += 2.0 * (1.0 / hp + 1.0 / hn)
            a[j, (j + 1) % m] += 1.0 / hn
            rhs[:, j] = 3.0 * (d[:, j - 1] + d[:, j])
        slopes = np.linalg.solve(a, rhs.T).T
        return np.concatenate([slopes, slopes[:, :1]], axis=1)
    # Clamped: a tridiagonal system, solved by the Thomas algorithm (long manoeuvre files).
    lower = np.zeros(n)
    diag = np.ones(n)
    upper = np.zeros(n)
    rhs = np.zeros((values.shape[0], n))
    rhs[:, 0], rhs[:, -1] = end_slopes
    lower[1:-1] = 1.0 / h[:-1]
    diag[1:-1] = 2.0 * (1.0 / h[:-1] + 1.0 / h[1:])
    upper[1:-1] = 1.0 / h[1:]
    rhs[:, 1:-1] = 3.0 * (d[:, :-1] + d[:, 1:])
    for j in range(1, n):
        w = lower[j] / diag[j - 1]
        diag[j] -= w * upper[j - 1]
        rhs[:, j] -= w * rhs[:, j - 1]
    slopes = np.empty_like(rhs)
    slopes[:, -1] = rhs[:, -1] / diag[-1]
    for j in range(n - 2, -1, -1):
        slopes[:, j] = (rhs[:, j] - upper[j] * slopes[:, j + 1]) / diag[j]
    return slopes
