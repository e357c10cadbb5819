"""The stability verdict's spectral-line test: white noise has none, a sine 10 dB-class in it is one."""

import numpy as np

from mract.experiments.verdicts import LINE_DB_MAX, spectral_line_db, stability_verdict


def test_white_noise_has_no_line_and_a_sine_is_one():
    rng = np.random.default_rng(1)
    worst = max(spectral_line_db(rng.normal(0.0, 0.05, 1000), 1000.0)[0] for _ in range(100))
    assert worst < LINE_DB_MAX - 3.0
    t = np.arange(1000) / 1000.0
    db, hz = spectral_line_db(rng.normal(0.0, 0.05, 1000) + 0.05 * np.sin(2 * np.pi * 37.0 * t), 1000.0)
    assert db > LINE_DB_MAX and abs(hz - 37.0) <= 4.0
    # a broad hump (noise through a low-pass) is not a line
    from scipy.signal import lfilter

    hump = lfilter([0.1], [1.0, -0.9], rng.normal(0.0, 1.0, 1000)) + rng.normal(0.0, 0.05, 1000)
    assert spectral_line_db(hump, 1000.0)[0] < LINE_DB_MAX


def test_each_test_of_the_verdict_can_fail():
    assert stability_verdict(0.0, 5.0, 0.05, 0.05)["stable"]
    assert not stability_verdict(0.02, 5.0, 0.05, 0.05)["stable"]
    assert not stability_verdict(0.0, 12.0, 0.05, 0.05)["stable"]
    assert not stability_verdict(0.0, 5.0, 0.2, 0.05)["stable"]
