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


# -- the sweep's figures (harness.sweep.figures), from a synthetic summary table ----------------------------
def _sweep_table(ratios: dict[tuple[float, float], float]):
    """A summary table of ok points (speed rpm, torque N·m) -> 2×/1× ratio; lines exactly at k·fm."""
    import pyarrow as pa

    from b2b_planetary.geometry import kinematics

    rows = []
    for (rpm, tq), ratio in ratios.items():
        fc = kinematics.carrier_frequency(rpm * kinematics.RAD_S_PER_RPM)
        row = {"gearbox": "default", "speed_rpm": rpm, "torque_nm": tq, "status": "ok", "fc_hz": fc,
               "ratio_2x_1x": ratio}
        for k in (1, 2, 3):
            row[f"order_{k}x"], row[f"amp_{k}x"] = 65.0 * k + (1 if tq > 300 else 0), 1.0 + tq / 100 + k
        rows.append(row)
    return pa.Table.from_pylist(rows)


def _drawn(monkeypatch):
    """The figure a sweep figure function draws, kept instead of written (it is inspected)."""
    from harness.sweep import figures as sweep_figures

    kept = {}

    def keep(fig, path):
        kept["fig"] = fig
        return path

    monkeypatch.setattr(sweep_figures, "save", keep)
    monkeypatch.setattr(sweep_figures, "fmu_natural_frequencies", lambda *a, **k: {100.0: np.array([700.0])})
    return sweep_figures, kept


def test_campbell_markers_sit_at_their_measured_speed(monkeypatch, tmp_path):
    """No per-load offset: every marker at the speed its point ran, on the frequency measured there."""
    sweep_figures, kept = _drawn(monkeypatch)
    table = _sweep_table({(s, t): 0.5 for s in (1000.0, 1500.0, 2000.0) for t in (100.0, 500.0, 900.0)})
    sweep_figures.campbell(table, "default", tmp_path / "x.fmu", tmp_path / "c.png")
    ax = kept["fig"].axes[0]
    offsets = np.vstack([c.get_offsets() for c in ax.collections if len(c.get_offsets())])
    rows = table.to_pylist()
    expected = sorted((r["speed_rpm"], r[f"order_{k}x"] * r["fc_hz"]) for r in rows for k in (1, 2, 3))
    assert sorted(map(tuple, offsets)) == pytest.approx(expected)
    # the loads differ by marker and colour instead
    styles = {(tuple(c.get_edgecolor()[0]), c.get_paths()[0].vertices.shape) for c in ax.collections}
    assert len(styles) == 3
    lo, hi = ax.get_xlim()
    assert 800.0 < lo < 1000.0 and hi > 2000.0  # the axis starts near the data, not at 0 rpm


def test_ratio_map_labels_read_and_its_scales_start_at_the_data(monkeypatch, tmp_path):
    """Each number contrasts with its cell (text colour by the cell's luminance); the axes show the grid's own
    speeds and loads (no −100 N·m); the colour scale is a log scale about 1 that close ratios do not stretch."""
    from harness.sweep.figures import luminance

    sweep_figures, kept = _drawn(monkeypatch)
    ratios = {(s, t): r for (s, t), r in zip([(s, t) for t in (100.0, 300.0, 500.0) for s in (1000.0, 2000.0)],
                                             (0.27, 0.32, 0.3, 0.9, 1.6, 3.5), strict=True)}
    sweep_figures.ratio_map(_sweep_table(ratios), "default", tmp_path / "r.png")
    ax = kept["fig"].axes[0]
    mesh = ax.collections[0]
    texts = [t for t in ax.texts if t.get_text()]
    assert len(texts) == 6
    for t in texts:
        x, y = t.get_position()
        cell = mesh.cmap(mesh.norm(float(t.get_text())))
        lum_cell = luminance(cell)
        lum_text = luminance(plt_colour(t.get_color()))
        contrast = (max(lum_cell, lum_text) + 0.05) / (min(lum_cell, lum_text) + 0.05)
        assert contrast >= 4.5, (t.get_text(), cell, t.get_color(), contrast)
    assert [tick.get_text() for tick in ax.get_yticklabels()] == ["100", "300", "500"]
    assert [tick.get_text() for tick in ax.get_xticklabels()] == ["1000", "2000"]
    assert ax.get_ylim() == pytest.approx((-0.5, 2.5)) and ax.get_xlim() == pytest.approx((-0.5, 1.5))
    assert mesh.norm.vmin == pytest.approx(0.27) and mesh.norm.vmax == pytest.approx(1 / 0.27)
    # 0.27 and 0.32 get neighbouring colours, not black and white
    near = [luminance(mesh.cmap(mesh.norm(v))) for v in (0.27, 0.32)]
    assert abs(near[0] - near[1]) < 0.1, near


def plt_colour(c):
    from matplotlib.colors import to_rgba

    return to_rgba(c)


def test_the_system_job_shows_progress_in_the_common_style(monkeypatch, tmp_path):
    """`harness system` counts its runs with harness.progress (a bar on a terminal, a line every 10 s when
    redirected), not with a transient bar per run that a terminal never got to show."""
    from harness.system import job

    seen = {"runs": []}

    class Recorder(prog.Progress):
        def __init__(self, *args, **kwargs):
            seen["progress"] = (args, kwargs)
            super().__init__(*args, **{**kwargs, "enabled": False})

    class Stop(Exception):
        pass

    def run(*args, progress=False, **kwargs):
        seen["runs"].append(progress)
        if len(seen["runs"]) == 2:
            raise Stop
        return {}

    monkeypatch.setattr(job, "ensure_system", lambda ssp, **kwargs: ssp)
    monkeypatch.setattr(job, "Progress", Recorder)
    monkeypatch.setattr(job, "run_libcosim", run)
    monkeypatch.setattr(job, "run_fmpy", run)
    with pytest.raises(Stop):
        job.system_job(tmp_path / "out", ssp=tmp_path / "rig.ssp", build=False, convergence_steps=(1e-4,))
    args, kwargs = seen["progress"]
    assert args[1:] == ("system", "runs") and kwargs.get("bar", True) is True and args[0] == 6 + 2
    assert seen["runs"] == [False, False]  # no bar per run under the job's bar


def _kept_paper_figure(monkeypatch):
    made = {}
    monkeypatch.setattr(figures, "_save", lambda fig, path: (made.setdefault("fig", fig), path)[1])
    return made


def _family(harmonic: int, lines: list[tuple[int, float]], largest: int):
    from harness.signal import Line, SidebandFamily

    made = [Line(harmonic, order, float(order), amp, order % 3 == 0, 65) for order, amp in lines]
    top = next(ln for ln in made if ln.order == largest)
    return SidebandFamily(harmonic, tuple(made), top, largest)


def test_line_labels_do_not_overlap(monkeypatch, tmp_path):
    """The run-up's order labels: 192 and 198 (close in order and height, 195 between them but higher) lean
    apart instead of colliding."""
    from matplotlib.pyplot import subplots

    fig, ax = subplots(figsize=(6.4, 4.8))
    families = [_family(3, [(192, 0.42), (195, 0.86), (198, 0.44)], 195),
                _family(2, [(126, 0.15), (129, 0.50), (132, 0.41), (135, 0.06)], 129)]
    ax.set_xlim(40, 220)
    ax.set_ylim(0, 1.9)
    figures._label_lines(ax, families, 40, 220, orders_only=True)
    fig.canvas.draw()
    boxes = {t.get_text(): t.get_window_extent() for t in ax.texts}
    names = sorted(boxes)
    overlapping = [(a, b) for i, a in enumerate(names) for b in names[i + 1:] if boxes[a].overlaps(boxes[b])]
    assert not overlapping, overlapping


def test_fig14_reference_lines_leave_the_peak_visible(monkeypatch, tmp_path):
    """The 1×fm and the paper's 325.6 Hz references no longer run through the plot beside the 325.9 Hz peak: k·fm
    as ticks at the top edge, the paper's lines as markers on the axis, both under the spectrum."""
    made = _kept_paper_figure(monkeypatch)
    fs = 10_000.0
    t = np.arange(int(2.0 * fs)) / fs
    spec = amplitude_spectrum(12.0 * np.sin(2 * np.pi * 325.9 * t), fs)
    figures.variable_load_spectrum(spec, 321.0, tmp_path / "fig14.png")
    ax = made["fig"].axes[0]
    spectrum = max(ax.lines, key=lambda ln: len(ln.get_xdata()))
    for ln in ax.lines:
        if ln is spectrum:
            continue
        assert ln.get_zorder() < spectrum.get_zorder()
        x, y = np.asarray(ln.get_xdata(), float), np.asarray(ln.get_ydata(), float)
        if np.ptp(x) == 0 and len(y) == 2:  # a vertical reference (axes coordinates in y): a short tick at the top
            assert y.min() >= 0.9, (x[0], y)


def test_run_up_motor_speed_is_not_drawn_like_an_order_line(monkeypatch, tmp_path):
    """The motor speed over the spectrogram is a dashed coloured line named in a legend, not a white line like
    the order ridges."""
    from matplotlib.colors import to_rgba

    made = _kept_paper_figure(monkeypatch)
    fs = 10_000.0
    t = np.arange(int(1.0 * fs)) / fs
    a = np.sin(2 * np.pi * (150 * t + 100 * t**2))
    figures.run_up_orders(t, a, 600 + 900 * t, amplitude_spectrum(a, fs), [], tmp_path / "run_up.png")
    twin = next(ax for ax in made["fig"].axes if "Motor speed" in ax.get_ylabel())
    (speed,) = twin.lines
    assert to_rgba(speed.get_color()) != to_rgba("w") and speed.get_linestyle() == "--"
    assert twin.get_legend() is not None and "motor speed" in twin.get_legend().get_texts()[0].get_text()


def test_fig5_6_names_the_paper_range_in_the_legend(monkeypatch, tmp_path):
    """No note inside the panel (it sat on the paper's lower line): the grey dashed lines are a legend entry."""
    made = _kept_paper_figure(monkeypatch)
    t = np.linspace(0, 0.02, 400)
    curves = {f"Sun-Planet{n}": (t, 4e8 + 1e8 * np.sign(np.sin(2 * np.pi * 321 * t + n))) for n in (1, 2, 3)}
    figures.stiffness_curves([("Sun", curves)], tmp_path / "fig5.png", suptitle="x", paper_ranges=[(2.7e8, 5.2e8)])
    ax = made["fig"].axes[0]
    assert not ax.texts, [t.get_text() for t in ax.texts]
    assert "paper's range at 100 N·m" in [t.get_text() for t in ax.get_legend().get_texts()]
