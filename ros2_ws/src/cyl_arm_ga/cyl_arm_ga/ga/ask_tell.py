"""What the GA and NSGA-II share as ask()/tell() algorithms: the options (settings given as
keywords override its fields), the encoding of the genes, the one `numpy.random.Generator`,
the budget, an optional initial population, and ask(): the batch to evaluate next, the same
one until it is told.

A subclass makes the batches (`_next_batch`: the initial one, then its offspring) and takes
their evaluation in its own `tell`.
"""

from dataclasses import replace

import numpy as np

from cyl_arm_ga.ga import operators as op
from cyl_arm_ga.ga.termination import MESSAGES
from cyl_arm_ga.strict_json import array_of_json


class AskTell:
    def __init__(self, options, initial_population, settings):
        self.options = replace(options, **settings)
        o = self.options
        lower, upper = o.bounds()
        self._encoding = (op.LogEncoding(lower, upper) if o.encoding == 'log'
                          else op.LinearEncoding(lower, upper))
        self._termination = o.termination()
        self._rng = np.random.default_rng(o.seed)
        self._initial = None
        if initial_population is not None:
            x0 = np.atleast_2d(np.asarray(initial_population, dtype=float))
            if (x0.ndim != 2 or x0.shape[1] != o.n_genes or x0.shape[0] > o.population_size
                    or not np.all(np.isfinite(x0))):
                raise ValueError('initial_population must be finite, of shape (k, '
                                 f'{o.n_genes}) with k <= population_size')
            self._initial = self._encoding.encode(x0)
        self._z = None             # the population (encoded), best first
        self._pending = None       # encoded individuals asked for and not yet told
        self.generation = -1       # 0 once the initial population is evaluated
        self.evaluations = 0
        self.history = []
        self.stop_reason = None

    @property
    def done(self):
        return self.stop_reason is not None

    @property
    def message(self):
        return MESSAGES.get(self.stop_reason, 'the run is in progress')

    def ask(self):
        """Individuals to evaluate next, shape (n, n_genes); the same batch until told."""
        if self.done:
            raise RuntimeError(f'the run is over ({self.stop_reason}): nothing to ask')
        if self._pending is None:
            z = self._next_batch()
            budget = self._termination.remaining(self.evaluations)
            self._pending = z if budget is None else z[:budget]
        return self._encoding.decode(self._pending)

    def _restore(self, state):
        """Take from a state_dict what both algorithms keep alike: the generator, the
        counts, the stop reason and the encoded initial, current and pending individuals."""
        self._rng.bit_generator.state = state['rng']
        self.generation = state['generation']
        self.evaluations = state['evaluations']
        self.stop_reason = state['stop_reason']
        self._initial = array_of_json(state['initial'])
        self._z = array_of_json(state['population'])
        self._pending = array_of_json(state['pending'])

    def _next_batch(self):
        raise NotImplementedError

    def _initial_batch(self):
        enc = self._encoding
        z = op.uniform_population(self.options.population_size, enc.z_lower, enc.z_upper,
                                  self._rng)
        if self._initial is not None:
            z[:self._initial.shape[0]] = self._initial
        return z
