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
