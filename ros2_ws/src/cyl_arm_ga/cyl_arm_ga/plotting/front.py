"""The front of a deployment tuning beside the presets, drawn headless (Agg, no pyplot)."""

import textwrap

import numpy as np

from cyl_arm_ga.plotting.colours import colour
from cyl_arm_ga.plotting.colours import FRONT_COLOUR
from cyl_arm_ga.plotting.colours import PRESET_NAMES


PRESET_MARKERS = {'conventional_smc': 's', 'fuzzy_smc': 'D', 'table2': '^'}


def front_figure(front_f, chosen, presets, chattering_limit, title, path):
    """Mean chattering (x) against mean ISE (y), log-log: the front, the chosen point, the
    presets of `presets` (name -> {'mean_ise', 'mean_chattering'}) and the limit."""
    # imported here: matplotlib takes longer to import than the optimizer needs to start
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.0, 5.0), dpi=100)
    ax = figure.add_subplot()
    f = np.asarray(front_f, dtype=float)
    order = np.argsort(f[:, 1])
    ax.plot(f[order, 1], f[order, 0], 'o-', color=FRONT_COLOUR, markersize=4, linewidth=0.8,
            label=f'front ({f.shape[0]} points)')
    if chosen is not None:
        ax.plot(f[chosen, 1], f[chosen, 0], '*', color=colour('GA-SMC'), markersize=16,
                markeredgecolor='black', markeredgewidth=0.6,
                label=f'GA-SMC, chosen: ISE {f[chosen, 0]:.4g}, chattering {f[chosen, 1]:.3g}')
    for name, values in presets.items():
        diverged = values.get('diverged_plants', 0)
        ax.plot(values['mean_chattering'], values['mean_ise'], PRESET_MARKERS.get(name, 'o'),
                color=colour(name), markersize=9, markeredgecolor='black',
                markeredgewidth=0.6,
                label=f'{PRESET_NAMES.get(name, name)}: ISE {values["mean_ise"]:.4g}, '
                      f'chattering {values["mean_chattering"]:.3g}'
                      + (f' ({diverged} plants diverged)' if diverged else ''))
    ax.axvline(chattering_limit, color='0.5', linestyle='--', linewidth=0.8,
               label=f'chattering limit {chattering_limit:.3g}')
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('mean chattering over the tuning plants (N/s, N·m/s)')
    ax.set_ylabel('mean ISE over the tuning plants')
    ax.set_title(textwrap.fill(title, 75), fontsize=10)  # a long title fits the figure
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(path)
    return path
