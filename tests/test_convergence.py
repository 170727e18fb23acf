"""The default internal step resolves the ring-acceleration spectrum up to 2.5 kHz."""


import numpy as np

import b2b_planetary as b
from b2b_planetary.geometry.kinematics import RAD_S_PER_RPM

W = 1500 * RAD_S_PER_RPM


def _lines(dt: float) -> tuple[np.ndarray, np.ndarray]:
    fc = b.carrier_frequency(W)
    n = int(round(4 / fc / 1e-4))  # 4 carrier periods = 8100 steps at 1500 rpm
    r = b.simulate(0.3 + n * 1e-4 + 1e-3, W, 100.0, 1e-4, dt=dt)
    x = r["test_ring_accel"][3000:3000 + n]
    x = x - x.mean()
    return np.fft.rfftfreq(n, 1e-4), np.abs(np.fft.rfft(x)) * 2 / n


def test_default_step_resolves_lines_below_2500_hz():
    f, ref = _lines(b.DEFAULT_DT / 8)
    _, ours = _lines(b.DEFAULT_DT)
    band = f < 2500.0
    err = np.max(np.abs(ours[band] - ref[band])) / ref[band].max()
    assert err < 5e-3, err
    coarse = _lines(b.DEFAULT_DT * 4)[1]
    # and the error does shrink with the step (the check can tell a converged step from a lucky one)
    assert np.max(np.abs(coarse[band] - ref[band])) > np.max(np.abs(ours[band] - ref[band]))
