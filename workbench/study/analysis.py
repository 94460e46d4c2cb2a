"""Measures the paper's claims are stated in (docs/model.md §7): spectra, the region swept by b,
transient length.  Pure functions on float64 arrays.
"""
import numpy as np
from scipy.spatial import ConvexHull, QhullError
from scipy.spatial.distance import cdist


def dominant_frequency(t_s, x, f_max_hz=None):
    """Frequency (Hz) of the largest spectral peak of x (N,) or (N, k) (components' powers summed).

    The mean (and a linear trend) is removed; the series is resampled onto a uniform grid if
    needed, Hann-windowed and zero-padded 8×, and the peak refined by a parabola through the
    log-power of its neighbours.
    """
    t = np.asarray(t_s, float)
    if len(t) < 16:
        return float("nan")  # too short a series to speak of a spectrum
    X = np.asarray(x, float).reshape(len(t), -1)
    dt = np.median(np.diff(t))
    tu = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    Xu = np.column_stack([np.interp(tu, t, X[:, j]) for j in range(X.shape[1])])
    A = np.vander(tu - tu.mean(), 2)
    Xu = Xu - A @ np.linalg.lstsq(A, Xu, rcond=None)[0]
    del A
    n = len(tu)
    nfft = 1 << int(np.ceil(np.log2(8 * n)))
    w = np.hanning(n)
    P = np.zeros(nfft // 2 + 1)
    # one component at a time, into buffers made once (a 30-day run's spectrum has 2²⁰ bins,
    # 17 MB complex; rfft pads x with zeros itself, in its output): the values of
    # |rfft(x * w, n=nfft)|² as that one expression computes them, without its temporaries
    x = np.empty(n)
    spectrum = np.empty(nfft // 2 + 1, complex)
    power = np.empty(nfft // 2 + 1)
    for j in range(Xu.shape[1]):
        np.multiply(Xu[:, j], w, out=x)
        np.fft.rfft(x, n=nfft, out=spectrum)
        np.abs(spectrum, out=power)
        power **= 2
        P += power
    del x, spectrum, power, Xu
    f = np.fft.rfftfreq(nfft, dt)
    P[0] = 0.0
    if f_max_hz is not None:
        P[f > f_max_hz] = 0.0
    i = int(np.argmax(P))
    if 0 < i < len(P) - 1 and np.all(P[i - 1:i + 2] > 0):
        a, b, c = np.log(P[i - 1:i + 2])
        shift = 0.5 * (a - c) / (a - 2 * b + c) if (a - 2 * b + c) != 0 else 0.0
        return float(f[i] + shift * (f[1] - f[0]))
    return float(f[i])


def swept_region_size(b):
    """Diameter (largest distance between two tips) of the point set b (N, 3): the size of the
    region swept by the vector b, the paper's "variation region"."""
    b = np.asarray(b, float)
    try:
        # the hull of the hulls of blocks of points is the hull of them all (an extreme point of
        # the set is extreme in its block): Qhull's memory stays that of one block (a 30-day run
        # at 10 s has 260 000 points, ~60 MB in Qhull at once)
        cand = b
        if len(b) > HULL_BLOCK:
            cand = np.concatenate([b[i:i + HULL_BLOCK][ConvexHull(b[i:i + HULL_BLOCK]).vertices]
                                   for i in range(0, len(b), HULL_BLOCK)])
        pts = cand[ConvexHull(cand).vertices]
    except (QhullError, ValueError):  # degenerate (flat or tiny) sets: use all points
        pts = b[:: max(1, len(b) // 2000)]
    if len(pts) < 2:
        return 0.0
    # the largest pairwise distance, a block of rows at a time: a long run's hull has ~15 000
    # vertices per 30 days, whose full distance matrix (pdist) would be ~0.9 GB
    block = max(1, DISTANCE_BLOCK // len(pts))
    return float(max(cdist(pts[i:i + block], pts[i:]).max() for i in range(0, len(pts), block)))


DISTANCE_BLOCK = 2_000_000   # distances per block (16 MB)
HULL_BLOCK = 32768           # points per block of the convex hull


def transient_end(t_s, deviation, fraction=0.01):
    """First time after which |deviation| (N,) stays below ``fraction`` of its initial value."""
    dev = np.abs(np.asarray(deviation, float))
    above = np.nonzero(dev > fraction * dev[0])[0]
    if len(above) == 0:
        return float(t_s[0])
    last = above[-1]
    return float(t_s[min(last + 1, len(t_s) - 1)])
