"""Slow, obviously correct reference implementations the fast code is checked against."""
import numpy as np


def b_vertical(f):
    """Sperling B_v(f), written out term by term from the published form."""
    f = np.asarray(f, dtype=float)
    numerator = 1.911 * f ** 2 + (0.25 * f ** 2) ** 2
    denominator = (1 - 0.277 * f ** 2) ** 2 + (1.563 * f - 0.0368 * f ** 3) ** 2
    return 0.588 * np.sqrt(numerator / denominator)


def weighted_rms_full_fft(x, fs, weight_of_f, band=(0.5, 30.0), detrend=True):
    """Two-sided FFT, weight every bin by |f|, inverse FFT, RMS in the time domain."""
    x = np.asarray(x, dtype=float)
    n = x.size
    t = np.arange(n)
    if detrend:
        slope, intercept = np.polyfit(t, x, 1)
        x = x - (slope * t + intercept)
    else:
        x = x - x.mean()
    spectrum = np.fft.fft(x)
    f = np.abs(np.fft.fftfreq(n, d=1.0 / fs))
    w = np.where((f >= band[0]) & (f <= band[1]), weight_of_f(np.maximum(f, 1e-12)), 0.0)
    w[0] = 0.0
    y = np.fft.ifft(spectrum * w).real
    return float(np.sqrt(np.mean(y ** 2)))


def wz_reference(x, fs, direction='vertical'):
    """W_z = 4.42 a^0.3 over the reference weighted RMS."""
    scale = 1.25 if direction == 'lateral' else 1.0
    a = weighted_rms_full_fft(x, fs, lambda f: scale * b_vertical(f))
    return 4.42 * a ** 0.3


def windows_reference(t_s, x, fs, window_s, hop_s):
    """np.interp onto the grid, then one reference W_z per window."""
    grid = np.arange(t_s[0], t_s[-1] + 1e-12, 1.0 / fs)
    y = np.interp(grid, t_s, x)
    n, h = int(round(window_s * fs)), int(round(hop_s * fs))
    return [wz_reference(y[a:a + n], fs) for a in range(0, y.size - n + 1, h)]


# ISO 2631-1 / ISO 8041-1 weighting parameters (reference facts file; Wc from the ISO 8041-1
# parameter table): f1, f2, f3, f4, Q4, f5, Q5, f6, Q6, K. None = stage absent.
ISO_PARAMETERS = {
    'Wb': (0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.9, 4.0, 0.95, 1.024),
    'Wc': (0.4, 100.0, 8.0, 8.0, 0.63, None, None, None, None, 1.0),
    'Wd': (0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None, 1.0),
    'Wk': (0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, 1.0),
}


def analog_tf(curve):
    """One rational analog transfer function ``(num, den)`` in s, built with numpy polynomials.

    ISO curves from the parameter table; 'sperling_vertical' / 'sperling_lateral' from the
    written-out B(f): |N(jf)|^2 = 1.911 f^2 + (0.25 f^2)^2 gives N(p) = p (sqrt(1.911) + 0.25 p)
    and the denominator's real and imaginary parts give 1 + 1.563 p + 0.277 p^2 + 0.0368 p^3,
    with p = s / (2 pi).
    """
    tp = 2 * np.pi
    if curve.startswith('sperling'):
        scale = 1.25 if curve.endswith('lateral') else 1.0
        num = 0.588 * scale * np.array([0.25 / tp ** 2, np.sqrt(1.911) / tp, 0.0])
        den = np.array([0.0368 / tp ** 3, 0.277 / tp ** 2, 1.563 / tp, 1.0])
        return num, den
    f1, f2, f3, f4, q4, f5, q5, f6, q6, k = ISO_PARAMETERS[curve]
    w = lambda f: tp * f  # noqa: E731
    q1 = 1 / np.sqrt(2)
    num = np.array([w(f2) ** 2, 0.0, 0.0])
    den = np.polymul([1, w(f1) / q1, w(f1) ** 2], [1, w(f2) / q1, w(f2) ** 2])
    num = np.polymul(num, [1 / w(f3), 1])
    den = np.polymul(den, [1 / w(f4) ** 2, 1 / (q4 * w(f4)), 1])
    if f5 is not None:
        num = np.polymul(num, [1, w(f5) / q5, w(f5) ** 2])
        den = np.polymul(den, [1, w(f6) / q6, w(f6) ** 2])
    return k * num, den
