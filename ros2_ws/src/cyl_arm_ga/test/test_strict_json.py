"""One JSON encoding of non-finite numbers across the project: null, in strict JSON."""

import json
import math

import numpy as np
import pytest

from cyl_arm_ga.strict_json import dumps
from cyl_arm_ga.strict_json import json_safe
from cyl_arm_ga.strict_json import number
from cyl_arm_ga.tuning.run_directory import RunDirectory


def strict_loads(text):
    """json.loads that refuses Infinity, -Infinity and NaN, as strict readers do."""
    def refuse(constant):
        raise ValueError(f'not strict JSON: {constant}')
    return json.loads(text, parse_constant=refuse)


def test_every_non_finite_float_is_null_and_numpy_becomes_python():
    value = {'a': math.inf, 'b': [-math.inf, 1.5, math.nan], 'c': np.array([1.0, np.inf]),
             'd': np.float64(-np.inf), 'e': np.int64(3), 'f': (2, 'x'), 4: None}
    assert json_safe(value) == {'a': None, 'b': [None, 1.5, None], 'c': [1.0, None],
                                'd': None, 'e': 3, 'f': [2, 'x'], '4': None}
    assert type(json_safe(np.float64(0.25))) is float


def test_dumps_is_strict_json_that_keeps_finite_values_exactly():
    values = [0.1, 1e-300, -2.5e12, math.inf]
    assert strict_loads(dumps(values)) == [0.1, 1e-300, -2.5e12, None]
    with pytest.raises(ValueError, match='not strict JSON: Infinity'):  # the control
        strict_loads(json.dumps(values))


def test_number_reads_null_back_as_the_fields_non_finite_value():
    assert number(None, math.inf) == math.inf
    assert number(None, -math.inf) == -math.inf
    assert number(0.5, math.inf) == 0.5
    assert number('-inf', 0.0) == -math.inf  # a file written before this encoding


def test_run_directory_files_are_strict_json(tmp_path):
    directory = RunDirectory(tmp_path)
    directory.write_json('result.json', {'best_fitness': math.inf,
                                         'genes': np.array([1.0, np.nan])})
    text = (tmp_path / 'result.json').read_text()
    assert strict_loads(text) == {'best_fitness': None, 'genes': [1.0, None]}
