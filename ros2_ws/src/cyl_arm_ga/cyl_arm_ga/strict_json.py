"""JSON as every file and message of the project writes it: strict (RFC 8259), non-finite
numbers as `null`.

JSON has no ∞ and no NaN. Python's `json` writes them as `Infinity` and `NaN`, which strict
readers (jq, JavaScript's JSON.parse, Go, rosbags' consumers) refuse, and strings such as
"inf" turn a number field into a string one. So every float that is not finite is written as
`null`, the one spelling across the project (docs/contract/interface.md, "JSON"); the reader
of a field knows what null means there: an unbounded torque limit, the +inf fitness of a
failed individual, a metric an episode does not define. numpy arrays and scalars are written
as lists and Python numbers (json_array / array_of_json: an array and back). This module
imports nothing of the project, so that any writer can use it.
"""

import json
import math

import numpy as np


def json_safe(value):
    """`value` with every non-finite float as None, numpy values as Python ones, tuples as
    lists and keys as strings: what `json.dumps(..., allow_nan=False)` accepts."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if hasattr(value, 'tolist'):
        return json_safe(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(value, **kwargs):
    """Strict JSON text of `value`, non-finite floats as null (keyword arguments as json's)."""
    return json.dumps(json_safe(value), allow_nan=False, **kwargs)


def json_array(a):
    """An array (or None) as nested lists of floats, non-finite values as None."""
    return None if a is None else json_safe(np.asarray(a, dtype=float))


def array_of_json(values, non_finite=math.inf):
    """The array json_array wrote, `non_finite` where it wrote null; None stays None."""
    if values is None:
        return None
    a = np.array(values, dtype=float)   # None -> nan
    return np.where(np.isnan(a), non_finite, a)


def number(value, non_finite):
    """A float read back from strict JSON: `non_finite` (say math.inf) where null was written.
    A string such as "inf" (files written before this encoding) reads as its float."""
    return non_finite if value is None else float(value)
