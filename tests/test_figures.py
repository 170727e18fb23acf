"""The figures read at a glance: long signals drawn as envelopes, the spectrogram with its colour bar; and the
progress lines of a redirected long command (harness.plotting, harness.paper.figures, harness.progress)."""

from __future__ import annotations

import io
import time

import numpy as np
import pytest

from harness import plotting
from harness import progress as prog
from harness.paper import figures
from harness.signal import amplitude_spectrum


def _long_signal(n: int = 50_000, fs: float = 10_000.0):
    """5 s of a mesh-like rectangular wave (~326 Hz) on a slow load swell, with noise."""
    t = np.arange(n) / fs
    rng = np.random.default_rng(0)
    y = 4e8 + 1e7 * np.sin(np.pi * t / t[-1]) + 1.3e8 * np.sign(np.sin(2 * np.pi * 325.9 * t))
    return t, y + 1e6 * rng.standard_normal(n)


def test_envelope_bounds_the_signal_in_far_fewer_points():
    t, y = _long_signal()
    env = plotting.envelope(t, y, bins=1000)
    assert len(env.t) == len(env.lo) == len(env.hi) == len(env.mean) == 1000
    assert len(env.t) * 20 <= len(y)
    # Every sample lies in its bin's band: the bins are consecutive runs of samples.
    edges = np.linspace(0, len(y), 1001).astype(int)
    which = np.repeat(np.arange(1000), np.diff(edges))
    assert np.all(env.lo[which] <= y) and np.all(y <= env.hi[which])
    # ... and the band is the tightest one: its bounds are samples of the bin.
    assert np.allclose(env.lo, [y[a:b].min() for a, b in zip(edges[:-1], edges[1:], strict=True)])
    assert np.allclose(env.hi, [y[a:b].max() for a, b in zip(edges[:-1], edges[1:], strict=True)])
    assert np.all((env.lo <= env.mean) & (env.mean <= env.hi))
    assert np.all(np.diff(env.t) > 0) and t[0] <= env.t[0] and env.t[-1] <= t[-1]


def test_envelope_of_a_short_signal_is_the_signal_and_bad_input_is_refused():
    t = np.linspace(0, 1, 50)
    env = plotting.envelope(t, t**2, bins=1000)
    assert np.array_equal(env.lo, t**2) and np.array_equal(env.hi, t**2)
    with pytest.raises(ValueError, match="one length"):
        plotting.envelope(t, t[:-1])
    with pytest.raises(ValueError, match="bins"):
        plotting.envelope(t, t, bins=0)


def test_plot_long_draws_a_band_for_a_long_signal_and_a_line_for_a_short_one():
    t, y = _long_signal()
    fig, ax = plotting.plt.subplots()
    env = plotting.plot_long(ax, t, y, label="k")
    assert env is not None and len(ax.collections) == 1  # the band
    assert max(len(line.get_xdata()) for line in ax.lines) <= 1000  # no 50 000-point line
    fig2, ax2 = plotting.plt.subplots()
    assert plotting.plot_long(ax2, t[:500], y[:500]) is None and len(ax2.lines) == 1
    plotting.plt.close(fig)
    plotting.plt.close(fig2)


def test_fig13_draws_the_long_run_as_an_envelope(tmp_path, monkeypatch):
    t, k = _long_signal()
    made = {}
    monkeypatch.setattr(figures, "_save", lambda fig, path: made.setdefault("fig", fig) and path)
    figures.stiffness_variable_load(t, k, tmp_path / "fig13.png")
    top = made["fig"].axes[0]
    assert len(top.collections) >= 1  # the min–max band
    assert max(len(line.get_xdata()) for line in top.lines) <= plotting.ENVELOPE_BINS
    plotting.plt.close(made["fig"])


def test_run_up_spectrogram_has_a_colour_bar_in_m_s2(tmp_path, monkeypatch):
    fs = 10_000.0
    t = np.arange(int(1.0 * fs)) / fs
    a = np.sin(2 * np.pi * (150 * t + 100 * t**2))
    spec = amplitude_spectrum(a, fs)
    made = {}
    real_save = figures._save
    monkeypatch.setattr(figures, "_save", lambda fig, path: (made.setdefault("fig", fig), real_save(fig, path))[1])
    path = figures.run_up_orders(t, a, 600 + 900 * t, spec, [], tmp_path / "run_up.png")
    assert path.stat().st_size > 0
    fig = made["fig"]
    # The spectrogram, its speed twin, the colour bar and the order spectrum: the extra Axes is labelled m/s².
    labels = [ax.get_ylabel() for ax in fig.axes]
    assert len(fig.axes) == 4
    assert any("m/s²" in lab and "dB" in lab for lab in labels), labels
    cbar = next(ax for ax in fig.axes if "dB" in ax.get_ylabel())
    assert cbar.get_label() == "<colorbar>"


class _Pipe(io.StringIO):
    def isatty(self) -> bool:
        return False


def test_redirected_progress_writes_periodic_lines_without_carriage_returns():
    out = _Pipe()
    with prog.Progress(4, "paper", "scenarios", stream=out, interval=0.05) as bar:
        for _ in range(4):
            time.sleep(0.12)  # a slow piece of work: a line or two comes while it runs
            bar.update()
    text = out.getvalue()
    lines = text.splitlines()
    assert "\r" not in text and "\x1b" not in text
    assert len(lines) >= 4, text
    assert all(line.startswith("paper: ") and "scenarios" in line and line.rstrip().endswith(("elapsed", "(done)"))
               for line in lines), text
    assert lines[-1].startswith("paper: 4/4 scenarios, ") and lines[-1].endswith("(done)")
    assert any(line.startswith(("paper: 1/4", "paper: 2/4", "paper: 3/4")) for line in lines[:-1]), text


def test_redirected_progress_counts_work_done_elsewhere_through_poll():
    out = _Pipe()
    done = {"n": 0}
    with prog.Progress(3, "paper", "scenarios", stream=out, interval=0.05, poll=lambda: done["n"], bar=False):
        for _ in range(3):
            time.sleep(0.12)
            done["n"] += 1
    lines = out.getvalue().splitlines()
    assert lines[-1].startswith("paper: 3/3 scenarios") and "\r" not in out.getvalue()
    assert any("paper: 0/3" in line or "paper: 1/3" in line for line in lines), lines


def test_disabled_progress_writes_nothing():
    out = _Pipe()
    with prog.Progress(2, "system", "runs", stream=out, interval=0.01, enabled=False) as bar:
        time.sleep(0.05)
        bar.update(2)
    assert out.getvalue() == ""


def test_ltca_note_says_once_where_the_tables_go(tmp_path, monkeypatch):
    monkeypatch.setenv("B2B_PLANETARY_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(prog, "_NOTED", set())
    err = _Pipe()
    path = prog.ltca_note(gearbox="hammami-2016", stream=err)
    assert path is not None and path.parent == tmp_path / "cache"
    prog.ltca_note(gearbox="hammami-2016", stream=err)  # once per process
    assert err.getvalue() == (f"building the LTCA mesh tables for hammami-2016 (first run: ~{prog.LTCA_BUILD_S} s; "
                              f"cached afterwards in {tmp_path / 'cache'})\n")
    path.parent.mkdir(parents=True)
    path.write_bytes(b"")
    monkeypatch.setattr(prog, "_NOTED", set())
    assert prog.ltca_note(stream=err) is None  # cached: no note


def test_a_redirected_sweep_reports_its_points(monkeypatch):
    """`harness sweep` uses the same style: redirected, it writes lines (it wrote nothing before)."""
    from harness.sweep import job

    out = _Pipe()
    monkeypatch.setattr("sys.stderr", out)
    bar = job._progress(3, True)
    for _ in range(3):
        bar.set_postfix_str("done 1, failed 0")
        bar.update(1)
    bar.close()
    lines = out.getvalue().splitlines()
    assert lines and lines[-1].startswith("sweep: 3/3 points, ") and lines[-1].endswith("(done)"), lines
    quiet = _Pipe()
    monkeypatch.setattr("sys.stderr", quiet)
    bar = job._progress(3, False)
    bar.update(3)
    bar.close()
    assert quiet.getvalue() == ""
