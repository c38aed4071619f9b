"""The report's figures, drawn headless (Agg) from the episodes read back from the bag.

Per scenario: joint trajectories against the reference (the paper's Fig. 4; Fig. 6 with the
disturbance), tracking errors (Figs. 5, 7), the applied torques and the sliding variables;
then the GA convergence, the robustness box plots and the chattering trade-off. Every figure
is a function of data (episode.Episode, dicts) returning the file it wrote.
Figures are matplotlib `Figure` objects saved through the Agg canvas, never pyplot: no
display, no global figure state. A controller has one colour in every figure
(cyl_arm_ga.plotting.colours). Signals that chatter (a sign law switches every period)
would paint a solid band over the other lines: the torque and sliding figures draw each
controller as its range and mean per short bin over the whole episode, and beside it a short
window sample by sample.
"""

import os

from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
import numpy as np

from cyl_arm_ga.plotting.colours import colour as color
from cyl_arm_ga.plotting.colours import FRONT_COLOUR
from cyl_arm_ga.plotting.colours import OTHER_COLOUR
from cyl_arm_ga.studies.dense_signals import banded
from cyl_arm_ga.studies.dense_signals import bin_periods
from cyl_arm_ga.studies.dense_signals import fit_window
from cyl_arm_ga.studies.dense_signals import layers
from cyl_arm_ga.studies.dense_signals import samples
from cyl_arm_ga.studies.dense_signals import yscale_threshold
from cyl_arm_ga.studies.dense_signals import zoom_window


JOINTS = ('θ1', 'q2', 'q3')
POSITION_UNITS = ('rad', 'm', 'm')
TORQUE_UNITS = ('N·m', 'N', 'N')
VELOCITY_UNITS = ('rad/s', 'm/s', 'm/s')
DPI = 100


def label(episode):
    if episode.diverged:
        return (f'{episode.controller} — diverged ({episode.reason} at '
                f't = {episode.diverged_at:g} s)')
    return episode.controller


def shade_disturbances(ax, scenario, with_label=True):
    """The disturbance windows of `scenario` as shaded spans."""
    for i, d in enumerate(scenario.disturbances):
        start = d['start']
        end = start + d['duration'] if d.get('duration') else ax.get_xlim()[1]
        unit = 'N·m' if d['joint'] == 1 else 'N'
        ax.axvspan(start, end, color='0.6', alpha=0.25, zorder=0,
                   label=(f'f_ext on joint {d["joint"]}: {d["magnitude"]:g} {unit}, '
                          f'{start:g}–{end:g} s') if with_label and i == 0 else None)


def _scenario_title(scenario):
    text = f'scenario {scenario.name} (Δ = {scenario.dt:g} s, T = {scenario.duration:g} s'
    return text + (', joint-3 disturbance)' if scenario.disturbances else ')')


def _joint_figure(episodes, scenario, what, ylabels, draw, path, yscale='linear',
                  reference=None, window=None, zoom=None):
    """One row per joint. `zoom` (t0, t1): the signals are drawn banded (range and mean per
    bin_periods) over the episode, and sample by sample over [t0, t1] in a second column."""
    per_bin = bin_periods(scenario)
    fig = Figure(figsize=(13, 8.5) if zoom else (10, 8.5))
    if zoom:
        grid = fig.subplots(3, 2, sharex='col', gridspec_kw={'width_ratios': (3, 1)})
        axes, zoomed = grid[:, 0], grid[:, 1]
    else:
        axes, zoomed = fig.subplots(3, 1, sharex=True), [None] * 3
    fig.subplots_adjust(left=0.08 if zoom else 0.1, right=0.98, bottom=0.07, top=0.86,
                        hspace=0.12, wspace=0.16)
    for i, ax in enumerate(axes):
        if reference is not None:
            t_ref, values = reference
            ax.plot(t_ref, values[:, i], 'k--', lw=1.2, label='reference $q_d$', zorder=5)
        zorders = layers(episodes, draw, i)
        for episode in episodes:
            drawn = draw(episode, i)
            if drawn is None:
                continue
            t, y = drawn
            text = label(episode) if i == 0 or reference is None else None
            if zoom:
                banded(ax, t, y, per_bin, color(episode.controller), text,
                        zorders[episode.controller])
                samples(zoomed[i], t, y, color(episode.controller), zoom)
            else:
                ax.plot(t, y, color=color(episode.controller), lw=0.9, label=text)
        ax.set_xlim(0.0, scenario.duration)
        shade_disturbances(ax, scenario, with_label=i == 0)
        if window is not None:
            fit_window(ax, episodes, draw, i, window)
        ax.set_ylabel(ylabels[i])
        if yscale == 'symlog':
            threshold = yscale_threshold(episodes, draw, i)
            for target in (ax, zoomed[i]):
                if target is not None:
                    target.set_yscale('symlog', linthresh=threshold)
        ax.grid(alpha=0.3)
        if zoom:
            shade_disturbances(zoomed[i], scenario, with_label=False)
            fit_window(zoomed[i], episodes, draw, i, zoom)
            zoomed[i].grid(alpha=0.3)
    axes[-1].set_xlabel('t [s]')
    if zoom:
        zoomed[-1].set_xlabel('t [s]')
        zoomed[0].set_title(f'{zoom[0]:g}–{zoom[1]:g} s, sample by sample', fontsize=9)
        axes[0].set_title(f'whole episode: band = range, line = mean over each '
                          f'{per_bin * scenario.dt * 1e3:g} ms ({per_bin} periods)',
                          fontsize=9)
    axes[0].legend(*_merged_legend(axes), fontsize=8, loc='best')
    fig.suptitle(f'{what}\n{_scenario_title(scenario)}\ncontrollers: '
                 + ', '.join(e.controller for e in episodes), fontsize=11)
    fig.savefig(path, dpi=DPI)
    return path


def _merged_legend(axes):
    """(handles, labels) of every axis, each label once, in the order first drawn."""
    handles, labels = [], []
    for ax in axes:
        for handle, text in zip(*ax.get_legend_handles_labels()):
            if text not in labels:
                handles.append(handle)
                labels.append(text)
    return handles, labels


def _ok(episode):
    return not episode.diverged and len(episode.t) > 1


def trajectories(episodes, scenario, path):
    """Fig. 4 (Fig. 6 with the disturbance): q_i(t) of each controller against q_d(t)."""
    recorded = [e.signals['reference'] for e in episodes if 'reference' in e.signals]
    reference = max(recorded, key=lambda r: len(r[0])) if recorded else None
    return _joint_figure(
        episodes, scenario, 'Joint trajectories against the reference',
        [f'{j} [{u}]' for j, u in zip(JOINTS, POSITION_UNITS)],
        lambda e, i: (e.t, e.q[:, i]) if len(e.t) else None, path, reference=reference)


def _error(e, i):
    if 'error' in e.signals:
        t, values = e.signals['error']
        return t, values[:, i]
    return None


def errors(episodes, scenario, path):
    """Fig. 5 (Fig. 7 with the disturbance): tracking errors e_i = q_d,i − q_i."""
    return _joint_figure(episodes, scenario, 'Tracking errors e = q_d − q',
                         [f'e({j}) [{u}]' for j, u in zip(JOINTS, POSITION_UNITS)], _error,
                         path)


def errors_zoom(episodes, scenario, path):
    """The tracking errors from t_from on (the e_max window: after the transient, or from
    the disturbance's onset), where the initial error of 0.99 no longer sets the scale."""
    start = scenario.error_window_start
    return _joint_figure([e for e in episodes if _ok(e)], scenario,
                         f'Tracking errors e = q_d − q from t = {start:g} s (the e_max window)',
                         [f'e({j}) [{u}]' for j, u in zip(JOINTS, POSITION_UNITS)], _error,
                         path, window=(start, scenario.duration)
                         if start < scenario.duration else None)


def torques(episodes, scenario, path):
    """τ_i applied over each control period (symlog: the gains span orders of magnitude)."""
    return _joint_figure(
        [e for e in episodes if _ok(e)], scenario, 'Applied torques/forces τ (symlog scale)',
        [f'τ({j}) [{u}]' for j, u in zip(JOINTS, TORQUE_UNITS)],
        lambda e, i: (e.t, e.tau[:, i]), path, yscale='symlog',
        zoom=zoom_window(scenario))


def sliding(episodes, scenario, path):
    """σ_i = s_i/b_i = ė_i + (a_i/b_i)·e_i, the sliding variable in velocity units (s_i itself
    scales with the gains, and the law depends only on a/b and λ/b)."""
    def draw(e, i):
        if 'surface' not in e.signals or e.diverged:
            return None
        t, values = e.signals['surface']
        return t, values[:, i] / e.genes[2 * i + 1]
    return _joint_figure(
        [e for e in episodes if _ok(e)], scenario,
        'Sliding variables σ = s/b = ė + (a/b)·e (symlog scale)',
        [f'σ({j}) [{u}]' for j, u in zip(JOINTS, VELOCITY_UNITS)], draw, path,
        yscale='symlog', zoom=zoom_window(scenario))


def convergence(histories, path):
    """GA convergence, one panel per GA run: the best fitness (ISE) so far and the median of
    each generation's episodes that stayed bounded; the diverged individuals (fitness 1e6,
    not plotted) counted per generation on the right axis."""
    fig = Figure(figsize=(6.0 * max(1, len(histories)), 4.5))
    axes = fig.subplots(1, max(1, len(histories)), squeeze=False)[0]
    for ax, history in zip(axes, histories):
        rows = history['rows']
        generation = np.array([r['generation'] for r in rows])
        best = np.array([r['best'] for r in rows], dtype=float)
        median = np.array([np.nan if r.get('median') is None else r['median'] for r in rows],
                          dtype=float)
        diverged = np.array([r.get('diverged') or 0 for r in rows])
        counts = ax.twinx()
        counts.bar(generation, diverged, width=1.0, color=OTHER_COLOUR, alpha=0.25, lw=0,
                   label='diverged individuals (right axis)')
        counts.set_ylim(0, max(1, 3 * diverged.max()))   # the bars keep to the lower third
        counts.yaxis.set_major_locator(MaxNLocator(integer=True))
        counts.set_ylabel('diverged individuals per generation', color=OTHER_COLOUR)
        ax.set_zorder(counts.get_zorder() + 1)
        ax.patch.set_visible(False)
        ga = color('GA-SMC')
        ax.plot(generation, median, color=FRONT_COLOUR, lw=0.9,
                label='median of the generation (bounded episodes)')
        ax.plot(generation, best, color=ga, lw=2.0, label='best so far')
        ax.set_yscale('log')
        ax.set_xlabel('generation')
        ax.set_ylabel('fitness = ISE [rad²·s, m²·s summed]')
        ax.set_title(f'GA on {history["scenario"]} (twin): best {best[-1]:.4g} after '
                     f'{generation[-1]} generations', fontsize=10)
        ax.grid(alpha=0.3, which='both')
        handles, labels = ax.get_legend_handles_labels()
        more_handles, more_labels = counts.get_legend_handles_labels()
        ax.legend(handles + more_handles, labels + more_labels, fontsize=8, loc='upper right')
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


ROBUSTNESS_LABELS = {'ise': 'ISE [rad²·s, m²·s]', 'e_max': 'e_max [rad or m]',
                     'chattering': 'chattering [N/s, N·m/s]', 'tau_peak': 'τ peak [N, N·m]'}


def _boxes(ax, controllers, metric, scenario):
    """One box per controller of `metric` over the plants (log scale), divergences noted."""
    names = list(controllers)
    data = [[v for v in controllers[n][metric] if v is not None] or [np.nan] for n in names]
    boxes = ax.boxplot(data, patch_artist=True, widths=0.6, showfliers=False,
                       medianprops={'color': 'black', 'lw': 1.2})
    for patch, name in zip(boxes['boxes'], names):
        patch.set_facecolor(color(name))
        patch.set_edgecolor(color(name))
        patch.set_alpha(0.45)
    # every plant as a point in the controller's colour: a box too thin to see keeps its
    # colour, and the outliers are the points beyond the whiskers
    jitter = np.random.default_rng(0)
    for k, (values, name) in enumerate(zip(data, names), start=1):
        ax.scatter(k + jitter.uniform(-0.18, 0.18, len(values)), values, s=7,
                   color=color(name), edgecolors='none', zorder=3)
    ax.set_xticks(range(1, len(names) + 1))
    ax.set_xticklabels([f'{n}\n({sum(controllers[n]["diverged"])} div.)'
                        if any(controllers[n]['diverged']) else n for n in names],
                       fontsize=7, rotation=20)
    if any(v > 0 for values in data for v in values):
        ax.set_yscale('log')
    ax.set_ylabel(ROBUSTNESS_LABELS.get(metric, metric))
    ax.set_title(f'{metric} — {scenario}', fontsize=9)
    ax.grid(alpha=0.3, axis='y')


def deployment_boxes(study, path):
    """Box plots of the chosen point and the presets over the acceptance plants, one row per
    deployment scenario."""
    scenarios = list(study['scenarios'])
    metrics = study['metrics']
    fig = Figure(figsize=(3.6 * len(metrics), 3.6 * len(scenarios)))
    axes = fig.subplots(len(scenarios), len(metrics), squeeze=False)
    for row, scenario in enumerate(scenarios):
        for col, metric in enumerate(metrics):
            _boxes(axes[row][col], study['scenarios'][scenario]['controllers'], metric,
                   scenario)
    fig.suptitle(f'Deployment conditions (one-period delay, actuator limits): {study["n"]} '
                 f'acceptance plants of seed {study["seed"]}, never seen in tuning', fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=DPI)
    return path


def robustness(study, path):
    """Box plots of each controller's metrics over the Monte Carlo plants (log scale)."""
    scenarios = list(study['scenarios'])
    metrics = study['metrics']
    fig = Figure(figsize=(3.6 * len(metrics), 3.6 * len(scenarios)))
    axes = fig.subplots(len(scenarios), len(metrics), squeeze=False)
    for row, scenario in enumerate(scenarios):
        controllers = study['scenarios'][scenario]['controllers']
        for col, metric in enumerate(metrics):
            _boxes(axes[row][col], controllers, metric, scenario)
    fig.suptitle(f'Robustness: {study["n"]} plants, m2, m3, I1 × U(1 ± {study["mass_range"]:g}), '
                 f'Fv ~ U(0, {study["friction_max"]}) (seed {study["seed"]}); no measurement '
                 'noise (not implemented in the sim)', fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    fig.savefig(path, dpi=DPI)
    return path


def tradeoff(study, path):
    """ISE against chattering of the GA's best for each chattering weight, the individuals
    it evaluated, and the presets for reference (log-log)."""
    fig = Figure(figsize=(8, 5.5))
    ax = fig.subplots()
    cloud = np.array([p for run in study['runs'] for p in run['evaluated']], dtype=float)
    if len(cloud):
        ax.scatter(cloud[:, 1], cloud[:, 0], s=4, color='0.75', label='individuals evaluated')
    front = [r for r in study['runs'] if not r['diverged']]
    ax.plot([r['chattering'] for r in front], [r['ise'] for r in front], 'o-',
            color=color('GA-SMC'), label='GA-SMC: GA best for ISE + w·chattering')
    for r in front:
        ax.annotate(f'w = {r["chattering_weight"]:g}', (r['chattering'], r['ise']),
                    textcoords='offset points', xytext=(5, 5), fontsize=8)
    for ref in study['references']:
        if not ref['diverged']:
            ax.plot(ref['chattering'], ref['ise'], 's', color=color(ref['name']), ms=8,
                    label=ref['name'])
    ax.set_xscale('log')
    ax.set_yscale('log')
    ax.set_xlabel('chattering = (1/T)·Σ|Δτ| [N/s, N·m/s summed]')
    ax.set_ylabel('ISE [rad²·s, m²·s summed]')
    limit = study['torque_limit']
    limited = '' if all(v is None for v in limit) else f', torque limit {limit}'
    ax.set_title(f'Chattering trade-off — scenario {study["scenario"]}, law smc (sign)'
                 f'{limited}', fontsize=10)
    ax.grid(alpha=0.3, which='both')
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def scenario_figures(episodes, scenario, directory):
    """The figures of one scenario; returns {kind: path}."""
    name = scenario.name
    os.makedirs(directory, exist_ok=True)
    return {kind: draw(episodes, scenario, os.path.join(directory, f'{kind}_{name}.png'))
            for kind, draw in (('trajectories', trajectories), ('errors', errors),
                               ('errors_zoom', errors_zoom), ('torques', torques),
                               ('sliding', sliding))}
