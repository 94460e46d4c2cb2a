"""The memory the CLI plans for a run's summary (claims.metrics_bytes) against what the summary's
largest parts allocate (tracemalloc), issue 22.2."""
import math
import tracemalloc

import numpy as np

from workbench.study import analysis, claims


def test_metrics_bytes_bounds_the_spectrum_of_b():
    # b over 100 000 rows at 10 s: a few orbital harmonics and noise (the FFT's size is what counts)
    n = 100_000
    t = 10.0 * np.arange(n)
    w = 2 * math.pi / 5520.0
    rng = np.random.default_rng(1)
    b = np.column_stack([np.sin(k * w * t + k) + 0.01 * rng.standard_normal(n) for k in (1, 2, 3)]) * 1e-6
    tracemalloc.start()
    try:
        tracemalloc.reset_peak()
        base = tracemalloc.get_traced_memory()[0]
        f = analysis.dominant_frequency(t, b, f_max_hz=10 * w / (2 * math.pi))
        region = analysis.swept_region_size(b)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    planned = claims.metrics_bytes(n)
    # numpy's arrays only (the FFT's own plan and work buffer are not traced): within the plan,
    # and the plan not far above them
    assert peak <= planned
    assert peak >= 0.35 * planned
    harmonic = f / (w / (2 * math.pi))
    assert abs(harmonic - round(harmonic)) < 0.01 and round(harmonic) in (1, 2, 3) and region > 0


def test_dominant_frequency_matches_the_plain_expression():
    # the buffered spectrum is the one expression's values, bit for bit
    n = 20_000
    t = 10.0 * np.arange(n) + 0.3 * np.sin(np.arange(n))    # not uniform: resampled
    rng = np.random.default_rng(2)
    x = np.column_stack([np.cos(0.002 * t), np.sin(0.0031 * t)]) + 0.1 * rng.standard_normal((n, 2))
    dt = np.median(np.diff(t))
    tu = np.arange(t[0], t[-1] + 0.5 * dt, dt)
    Xu = np.column_stack([np.interp(tu, t, x[:, j]) for j in range(2)])
    A = np.vander(tu - tu.mean(), 2)
    Xu = Xu - A @ np.linalg.lstsq(A, Xu, rcond=None)[0]
    nfft = 1 << int(np.ceil(np.log2(8 * len(tu))))
    wdw = np.hanning(len(tu))
    P = np.zeros(nfft // 2 + 1)
    for j in range(2):
        P += np.abs(np.fft.rfft(Xu[:, j] * wdw, n=nfft)) ** 2
    f = np.fft.rfftfreq(nfft, dt)
    P[0] = 0.0
    i = int(np.argmax(P))
    a, bb, c = np.log(P[i - 1:i + 2])
    want = f[i] + 0.5 * (a - c) / (a - 2 * bb + c) * (f[1] - f[0])
    assert analysis.dominant_frequency(t, x) == want


def test_the_cli_check_counts_the_summary_per_row():
    from workbench.study import simulate as sim
    for n in np.geomspace(1e3, 3e7, 40):
        assert claims.metrics_bytes(n) <= sim.SUMMARY_BYTES_PER_ROW * n
    p = sim.preset("I", "solar", duration_s=30 * 86400.0)
    plain, with_summary = sim.estimate(p), sim.estimate(p, summary=True)
    assert with_summary.streamed and with_summary.bytes - plain.bytes == sim.SUMMARY_BYTES_PER_ROW * plain.rows
