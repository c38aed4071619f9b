"""The in-process twin (SPEC 6.4): the population fitness, one episode with its trajectory and
metrics, divergence, determinism, and the benchmark figures of SPEC 4."""

import numba
import numpy as np
import pytest

from cyl_arm_ga.episodes.metrics import DIVERGED_FITNESS
from cyl_arm_ga.episodes.twin import Twin
from cyl_arm_sim.integrator import advance
from cyl_arm_sim.integrator import RUNNING
from cyl_arm_sim.integrator import step_time
from cyl_arm_sim.plant_sets import plant_set
from cyl_arm_sim.scenarios import get_scenario
from cyl_arm_smc.laws import control
from cyl_arm_smc.laws import new_state
from cyl_arm_smc.presets import load_preset


TABLE2 = [2.1815, 0.0008, 2.2091, 0.0012, 1.6590, 0.0002, 52.0574, 47.3860, 49.9532]
CONVENTIONAL = [20.0, 1.0] * 3 + [50.0] * 3


def population(n, seed=0):
    """The two presets and random stable gain sets (a/b·Δ well below 1 at 1 kHz)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(5.0, 40.0, (n, 3))
    b = rng.uniform(0.5, 2.0, (n, 3))
    lam = rng.uniform(10.0, 100.0, (n, 3))
    genes = np.concatenate([np.stack([a, b], axis=2).reshape(n, 6), lam], axis=1)
    return np.vstack([CONVENTIONAL, TABLE2, genes])


@pytest.fixture(scope='module')
def twins():
    cache = {}

    def get(name, **kwargs):
        key = (name, tuple(sorted(kwargs.items())))
        if key not in cache:
            cache[key] = Twin(get_scenario(name), **kwargs)
        return cache[key]
    return get


@pytest.mark.parametrize('name, kwargs', [
    ('paper', {}),
    ('1khz_disturbed', {}),
    ('1khz', {'boundary_layer': 0.05}),
    ('1khz', {'law': 'fuzzy_smc'}),
])
def test_population_fitness_equals_each_episodes_ise(twins, name, kwargs):
    twin = twins(name, **kwargs)
    genes = population(4)
    fitness = twin.fitness(genes)
    assert fitness.shape == (len(genes),)
    for individual, value in zip(genes, fitness):
        episode = twin.episode(individual)
        if episode.diverged:
            assert value == DIVERGED_FITNESS == episode.fitness
        else:
            assert value == pytest.approx(episode.metrics['ise'], rel=1e-12)
            assert episode.fitness == episode.metrics['ise']


def test_table2_diverges_at_1khz_and_gets_the_penalty(twins):
    """a·Δ/b = 2727 × 1e-3 ≫ 1: the paper's gains are unstable at a usual ROS rate."""
    twin = twins('1khz')
    fitness = twin.fitness([CONVENTIONAL, TABLE2])
    episode = twin.episode(TABLE2)
    assert episode.diverged and episode.reason == 'state_bound'
    assert 0.0 <= episode.diverged_at < 0.1
    assert fitness[1] == DIVERGED_FITNESS == episode.fitness == 1e6
    assert fitness[0] < 1.0
    # ... and does not at 10 kHz
    assert not twins('paper').episode(TABLE2).diverged


def test_fitness_is_deterministic_and_per_individual(twins):
    twin = twins('1khz_disturbed')
    genes = population(6, seed=1)
    first = twin.fitness(genes)
    np.testing.assert_array_equal(twin.fitness(genes), first)
    order = np.random.default_rng(2).permutation(len(genes))
    np.testing.assert_array_equal(twin.fitness(genes[order]), first[order])
    np.testing.assert_array_equal(twin.fitness(genes[3]), first[3:4])
    a, b = twin.episode(genes[2]), twin.episode(genes[2])
    for name in ('t', 'q', 'tau'):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name, (t, values) in a.signals.items():
        np.testing.assert_array_equal(t, b.signals[name][0])
        np.testing.assert_array_equal(values, b.signals[name][1])
    assert a.metrics == b.metrics


def test_populations_give_the_same_bits_on_one_thread_and_on_all():
    """Each episode writes only its own results: one thread or several, early divergences
    (Table 2 at 1 kHz) or not, the arrays are the same to the last bit."""
    twin = Twin(get_scenario('1khz'), plants=plant_set(2, 3))
    genes = np.vstack([population(5, seed=3), [TABLE2] * 2])
    phi = np.linspace(0.0, 0.1, len(genes))
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip('numba has one thread on this machine')
    previous = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = twin.population(genes), twin.plant_set_objectives(genes, boundary_layers=phi)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        every = twin.population(genes), twin.plant_set_objectives(genes, boundary_layers=phi)
    finally:
        numba.set_num_threads(previous)
    arrays = [(a, b) for a, b in zip(one[0], every[0])]
    arrays += [(getattr(one[1], name), getattr(every[1], name))
               for name in ('ise', 'chattering', 'status')]
    for a, b in arrays:
        assert a.tobytes() == b.tobytes()
    assert one[0][1][-1] != RUNNING  # Table 2 diverged early, the others ran to the end


def test_scaled_gains_have_the_same_fitness(twins):
    """SPEC 5's flat directions: (a_i, b_i, λ_i) → k·(a_i, b_i, λ_i) changes nothing (k = 2^n:
    exactly; the sign law depends only on a/b and λ/b)."""
    genes = np.array(CONVENTIONAL)
    scaled = genes.copy()
    scaled[[0, 1, 6]] *= 8.0
    scaled[[4, 5, 8]] *= 0.25
    fitness = twins('1khz').fitness([genes, scaled])
    assert fitness[0] == fitness[1]


def test_episode_trajectory_signals_and_metrics(twins):
    twin = twins('paper')
    episode = twin.episode(CONVENTIONAL)
    scenario = twin.scenario
    assert not episode.diverged and episode.reason == '' and episode.diverged_at is None
    assert episode.steps == scenario.steps == 20_000
    assert episode.q.shape == episode.tau.shape == (20_000, 3)
    assert episode.genes == tuple(CONVENTIONAL)
    # t_k = k·Δ from integer nanoseconds, as a JointState stamp carries it
    np.testing.assert_array_equal(episode.t, [step_time(k, 100_000) for k in range(20_000)])
    tau, q = episode.tau, episode.q
    (t_d, q_d), (t_e, e) = episode.signals['reference'], episode.signals['error']
    np.testing.assert_array_equal(t_d, episode.t)
    np.testing.assert_array_equal(t_e, episode.t)
    s = episode.signals['surface'][1]
    np.testing.assert_array_equal(e, q_d - q)
    np.testing.assert_array_equal(q[0], [0.01, 0.01, 0.01])
    assert episode.metrics['ise'] == pytest.approx(1e-4 * np.sum(e ** 2), rel=1e-12)
    assert episode.metrics['normalized_ise'] == episode.metrics['ise'] / 2.0
    assert episode.metrics['tau_peak'] == np.abs(tau).max()
    assert np.abs(s[-1]).max() < 1e-2  # on the sliding surface at the end


def test_twin_is_the_nodes_loop(twins):
    """The twin's episode is, to the last bit, the loop the smc and sim nodes run in lockstep:
    control at t_k on the published state, then advance one period with that command."""
    twin = twins('1khz_disturbed')
    scenario = twin.scenario
    genes = np.array(CONVENTIONAL)
    x = np.array(scenario.initial_state)
    state, out = new_state(), np.zeros((5, 3))
    taus, positions = [], []
    for k in range(scenario.steps):
        t = step_time(k, scenario.period_ns)
        positions.append(x[:3].copy())
        control(t, x, genes, twin.settings, twin.reference, twin.nominal, state, out)
        taus.append(out[0].copy())
        assert advance(x, out[0], t, scenario.dt, scenario.substeps, twin.plant,
                       twin.disturbances, 1.0) == RUNNING
    episode = twin.episode(genes)
    np.testing.assert_array_equal(episode.tau, taus)
    np.testing.assert_array_equal(episode.q, positions)


def test_invalid_gains_are_refused_by_episode(twins):
    genes = list(CONVENTIONAL)
    genes[3] = 0.0
    with pytest.raises(ValueError, match=r'c4 \(b2, the ė weight\) must be > 0'):
        twins('1khz').episode(genes)


# The conventional SMC's peak error after the disturbance onset (SPEC 4: "close to the paper's
# 0.5303"). Measured: 0.5455 at 10 kHz ('paper_disturbed'), on joint 3 (the pulsed one).
def test_conventional_smc_peak_error_under_the_pulse(twins):
    episode = twins('paper_disturbed').episode(CONVENTIONAL)
    assert not episode.diverged
    e_max = episode.metrics['e_max']
    assert 0.4 <= e_max <= 0.7, e_max
    assert e_max == episode.metrics['e_max_per_joint'][2]
    onset = int(0.5 / 1e-4)
    e_3 = episode.signals['error'][1][:, 2]
    assert np.abs(e_3[:onset]).max() > e_max  # the initial error, 0.99
    assert np.abs(e_3[onset - 100:onset]).max() < 0.05  # tracking before
    nominal = twins('paper').episode(CONVENTIONAL)
    assert nominal.metrics['e_max'] < 0.05  # the pulse, not the law, makes the peak


# -- deployment conditions (SPEC 4.1) and plant sets ----------------------------------------
def _deployed_loop(twin, genes, plant):
    """The delayed, saturated loop written out: the command of t_k is applied over
    [t_(k+1), t_(k+2)), 0 over [0, Δ), each τ_i clipped to ±limit_i."""
    scenario = twin.scenario
    x = np.array(scenario.initial_state)
    state, out = new_state(), np.zeros((5, 3))
    pending = np.zeros(3)
    applied, errors = [], []
    for k in range(scenario.steps):
        t = step_time(k, scenario.period_ns)
        control(t, x, np.asarray(genes, float), twin.settings, twin.reference, twin.nominal,
                state, out)
        errors.append(out[2].copy())
        tau = np.clip(pending, -np.array(scenario.actuator_limit), scenario.actuator_limit)
        pending = out[0].copy()
        applied.append(tau)
        assert advance(x, tau, t, scenario.dt, scenario.substeps, plant.as_array(),
                       twin.disturbances, 1.0) == RUNNING
    return np.array(applied), np.array(errors)


def test_deploy_episode_is_the_delayed_saturated_loop():
    scenario = get_scenario('1khz_deploy_disturbed')
    plants = plant_set(2, 4)
    twin = Twin(scenario, plants=plants)
    for index in (0, 3):
        applied, errors = _deployed_loop(twin, CONVENTIONAL, plants[index])
        episode = twin.episode(CONVENTIONAL, plant=index)
        np.testing.assert_array_equal(episode.tau, applied)
        np.testing.assert_array_equal(episode.signals['error'][1], errors)
    assert np.all(applied[0] == 0.0)
    assert np.abs(applied[:, 0]).max() == 3000.0  # the pulse drives joint 1 into its limit


def test_plant_set_objectives_are_each_pairs_episode():
    scenario = get_scenario('1khz_deploy')
    twin = Twin(scenario, plants=plant_set(2, 5))
    genes = population(3, seed=4)
    phi = np.array([0.0, 0.01, 0.1, 0.0, 0.5])
    result = twin.plant_set_objectives(genes, boundary_layers=phi)
    assert result.ise.shape == result.chattering.shape == result.diverged.shape == (5, 5)
    assert result.diverged.dtype == bool
    for n, individual in enumerate(genes):
        own = Twin(scenario, boundary_layer=phi[n], plants=twin.plants)
        for j in range(5):
            episode = own.episode(individual, plant=j)
            assert result.diverged[n, j] == episode.diverged
            if not episode.diverged:
                assert result.ise[n, j] == episode.metrics['ise']
                assert result.chattering[n, j] == pytest.approx(
                    episode.metrics['chattering'], rel=1e-12)
    assert not result.diverged[:2].any()  # the conventional SMC and Table 2, every plant


def test_table2_saturates_instead_of_diverging_under_the_actuator_limits():
    twin = Twin(get_scenario('1khz_deploy'), plants=plant_set(2, 3))
    result = twin.plant_set_objectives([TABLE2])
    assert not result.diverged.any()
    assert np.all(result.ise > 10.0)


def test_plant_set_objectives_refuse_bad_boundary_layers():
    twin = Twin(get_scenario('1khz_deploy'))
    with pytest.raises(ValueError, match='boundary_layers needs 2 finite values >= 0'):
        twin.plant_set_objectives([CONVENTIONAL] * 2, boundary_layers=[0.1, -1.0])
    with pytest.raises(ValueError, match='boundary_layers apply to the smc law'):
        Twin(get_scenario('1khz_deploy'), law='fuzzy_smc').plant_set_objectives(
            [CONVENTIONAL], boundary_layers=[0.1])


# The presets' metrics on the nominal plant under deployment conditions, as measured.
@pytest.mark.parametrize('preset, ise, chattering', [
    ('conventional_smc', 0.518, 2.0e6),
    ('fuzzy_smc', 0.557, 1.9e6),
])
def test_presets_under_deployment_conditions(preset, ise, chattering):
    config = load_preset(preset)
    twin = Twin(get_scenario('1khz_deploy'), law=config.law, phi_s=config.phi_s,
                phi_r=config.phi_r)
    episode = twin.episode(config.genes)
    assert not episode.diverged
    assert episode.metrics['ise'] == pytest.approx(ise, abs=5e-4)
    assert episode.metrics['chattering'] == pytest.approx(chattering, rel=0.03)
    assert np.all(np.array(episode.metrics['tau_peak_per_joint']) < [3000.0, 6000.0, 6000.0])


def test_table2_under_deployment_conditions_is_saturated():
    episode = Twin(get_scenario('1khz_deploy')).episode(TABLE2)
    assert not episode.diverged
    assert episode.metrics['ise'] == pytest.approx(19.2, abs=0.05)
    assert episode.metrics['tau_peak_per_joint'] == [3000.0, 6000.0, 6000.0]
