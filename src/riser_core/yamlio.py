"""The one YAML reader of every file the project reads (parameters, faults, sweep specs, sensors, bag metadata).

PyYAML implements YAML 1.1, where a float needs a dot: `1e-4` and `1E6` are read as text, so a faults file with
`std: 1e-4` was refused as "not a number". `Loader` is PyYAML's safe loader with the YAML 1.2 core-schema
float rule instead: `1e-4`, `1E6`, `.5`, `-2.5e+3`, `+1.`, `.inf`, `.nan` are floats; integers, booleans and
names are read as before.

Where PyYAML has its libyaml binding (its wheels do), the document is scanned and parsed by libyaml
(`yaml.CSafeLoader`), about six times faster than the pure-Python parser: reading the paper defaults took
14 ms of CPU in Python and 2 ms with libyaml (quiet 2-core machine), in every process that loads parameters
(each node, each command line run, each test that builds a scenario). The resolver and the constructor, where the float rule lives, are the same
Python classes either way, so both read every document alike.
"""
from __future__ import annotations

import re
from typing import Any

import yaml

FLOAT_TAG = "tag:yaml.org,2002:float"

# YAML 1.2 core schema floats (https://yaml.org/spec/1.2.2/#1023-core-schema), plus 1.1's `1_000.5` digit groups
FLOAT_12 = re.compile(r"""^(?:
     [-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)[eE][-+]?[0-9]+
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""", re.X)


# libyaml's parser where PyYAML was built with it, the Python parser otherwise
_Base: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class Loader(_Base):
    """PyYAML's safe loader with the YAML 1.2 float resolver (see the module docstring)."""


# replace (not add to) the YAML 1.1 float rule, on this class only (SafeLoader keeps its own table)
Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != FLOAT_TAG]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver(FLOAT_TAG, FLOAT_12, list("-+0123456789."))


def safe_load(stream: Any) -> Any:
    """yaml.safe_load with YAML 1.2 floats: the document in `stream` (text or a file)."""
    return yaml.load(stream, Loader=Loader)  # noqa: S506 - Loader is a SafeLoader
