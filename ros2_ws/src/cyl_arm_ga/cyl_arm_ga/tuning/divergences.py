"""The diverged individuals of a run: a count per generation for the display, the detail in
the run directory's `diverged.csv` (one row per diverged episode) and at debug level.

A diverged individual costs the penalty fitness and the search goes on, so the display gives
it one cell of the generation's row: how many diverged and the worst reason among them
(`singular_inertia`, the plant's own M turned singular, before `state_bound`, the state left
the bounds of SPEC 1.3).
"""

import csv
import math
import os


# Worst first; a reason not listed (e.g. one reported by a worker) ranks after these.
REASON_ORDER = ('singular_inertia', 'state_bound')
SHORT_REASONS = {'singular_inertia': 'singular M', 'state_bound': 'state bound'}
DIVERGED_FILE = 'diverged.csv'


def worst_reason(reasons):
    """The worst of `reasons` by REASON_ORDER ('' for none)."""
    reasons = [r for r in reasons if r]
    if not reasons:
        return ''
    return min(reasons, key=lambda r: REASON_ORDER.index(r) if r in REASON_ORDER
               else len(REASON_ORDER))


def diverged_cell(count, reason, width):
    """The display's cell: the count right-aligned in `width` characters, then the worst
    reason, short ('      3 state bound'); the count alone when it is 0."""
    if not count:
        return f'{0:{width}d}'
    return f'{count:{width}d} {SHORT_REASONS.get(reason, reason)}'.rstrip()


class DivergenceLog:
    """The diverged episodes of a run, kept in `<run directory>/diverged.csv`.

    `fields` name the columns after 'generation' and 'individual' (each run's own: the
    episode's reason and time, or the plants a gain set diverged on, then its genes);
    `add(generation, individual, values)` takes one row, `write()` rewrites the file
    atomically. A resumed run keeps the rows already written."""

    def __init__(self, directory, fields, resume=False):
        self.directory = directory
        self.fields = ('generation', 'individual', *fields)
        self.rows = []
        path = directory.file(DIVERGED_FILE)
        if resume and os.path.isfile(path):
            with open(path, newline='') as stream:
                self.rows = list(csv.reader(stream))[1:]

    def add(self, generation, individual, values):
        self.rows.append([generation, individual, *(_cell(v) for v in values)])

    def write(self):
        self.directory.write_rows(DIVERGED_FILE, self.fields, self.rows)


def _cell(value):
    if isinstance(value, float) and not math.isfinite(value):
        return ''
    return value
