"""Signals too dense to plot line by line, drawn so that a reader can see them.

A sign law switches its command every control period: over a whole episode its line paints a
solid band over every other controller's. Such a signal is drawn as its range (a band) and
its mean (a line) per short bin of an even number of periods, so that the switching averages
to the equivalent control, and beside it a short window sample by sample. The smoother a
controller's signal, the higher it is layered.
"""

import numpy as np


BINS = 400           # bins of a banded signal over an episode (range and mean per bin)
ZOOM_PERIODS = 40    # control periods in the sample-by-sample window


def bin_periods(scenario):
    """Control periods per bin of a banded signal: about BINS bins per episode, an even
    number, so that a command switching every period averages to its equivalent control."""
    return max(2, 2 * round(scenario.steps / (2 * BINS)))


def layers(episodes, draw, i):
    """{controller: zorder} of joint i's lines: the smoother a signal, the higher it is drawn,
    so that a chattering controller's mean never hides a smooth one."""
    roughness = {}
    for episode in episodes:
        drawn = draw(episode, i)
        if drawn is not None and len(drawn[1]) > 1:
            roughness[episode.controller] = float(np.mean(np.abs(np.diff(drawn[1]))))
    order = sorted(roughness, key=roughness.get, reverse=True)
    return {name: 3 + rank for rank, name in enumerate(order)}


def banded(ax, t, y, per_bin, colour, text, zorder):
    """y(t) as its range (a band) and its mean (a line) over bins of `per_bin` samples: a
    signal that switches every period stays a readable band, a smooth one stays a line."""
    n = len(t) // per_bin * per_bin
    if n == 0:
        ax.plot(t, y, color=colour, lw=0.9, label=text, zorder=zorder)
        return
    bins = np.asarray(y[:n], dtype=float).reshape(-1, per_bin)
    centres = np.asarray(t[:n], dtype=float).reshape(-1, per_bin).mean(axis=1)
    ax.fill_between(centres, bins.min(axis=1), bins.max(axis=1), color=colour, alpha=0.15,
                    lw=0, step='mid', zorder=1)
    ax.plot(centres, bins.mean(axis=1), color=colour, lw=1.0, label=text, zorder=zorder)


def samples(ax, t, y, colour, zoom):
    """y(t) over [t0, t1] as held values (each τ is held over its period)."""
    inside = (t >= zoom[0]) & (t <= zoom[1])
    ax.plot(t[inside], y[inside], color=colour, lw=0.9, drawstyle='steps-post', marker='.',
            markersize=2.5)


def zoom_window(scenario):
    """ZOOM_PERIODS periods from the start of the e_max window (after the transient, or the
    disturbance's onset); the last ZOOM_PERIODS of an episode that ends before that."""
    length = ZOOM_PERIODS * scenario.dt
    start = min(scenario.error_window_start, max(0.0, scenario.duration - length))
    return start, min(scenario.duration, start + length)


def fit_window(ax, episodes, draw, i, window):
    """x limits `window`, y limits from what is drawn inside it (not the transient)."""
    low, high = np.inf, -np.inf
    for episode in episodes:
        drawn = draw(episode, i)
        if drawn is None:
            continue
        t, y = drawn
        inside = y[(t >= window[0]) & (t <= window[1])]
        if len(inside):
            low, high = min(low, inside.min()), max(high, inside.max())
    ax.set_xlim(*window)
    if np.isfinite(low) and high > low:
        margin = 0.05 * (high - low)
        ax.set_ylim(low - margin, high + margin)


def yscale_threshold(episodes, draw, i):
    """symlog linear range: the power of ten below the smallest controller's typical
    magnitude (a power of ten keeps the tick labels clean)."""
    levels = []
    for episode in episodes:
        drawn = draw(episode, i)
        if drawn is not None and len(drawn[1]):
            level = np.median(np.abs(drawn[1]))
            if level > 0:
                levels.append(level)
    return 10.0 ** np.floor(np.log10(max(min(levels) / 2, 1e-12))) if levels else 1.0
