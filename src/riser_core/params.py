"""Parameters: one source of truth (config/paper.yaml), flat dotted keys, typed overrides.

The defaults file is a ROS 2 parameter file; its `/**: ros__parameters:` section is read here as a nested
mapping and flattened to keys such as ``riser.EI``. A user file (same format, or a plain nested mapping)
and ``key=value`` overrides are merged on top. Every key and its type come from the defaults: an unknown
key or a value of the wrong type is a :class:`ConfigError` that names the key and what is allowed.
"""
from __future__ import annotations

import copy
from importlib import resources
from pathlib import Path
from typing import Any, Union
from collections.abc import Mapping, Sequence

import yaml

from .errors import ConfigError
from .tables.descriptors import BY_NAME
from .yamlio import safe_load

Value = Union[bool, int, float, str, list]
Params = dict  # flat mapping: dotted key -> Value

ROS_WILDCARD = "/**"
ROS_PARAMS = "ros__parameters"


def defaults_path() -> Path:
    """Path of the packaged paper defaults (also installed as the ROS parameter file)."""
    return Path(str(resources.files("riser_core") / "config" / "paper.yaml"))


def _flatten(tree: Mapping[str, Any], prefix: str = "") -> Params:
    flat: Params = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def _ros_section(doc: Any, source: str) -> Mapping[str, Any]:
    """Return the parameter tree of a ROS parameter file (`/**` or any node section), or a plain tree."""
    if not isinstance(doc, Mapping):
        raise ConfigError(f"{source}: expected a YAML mapping of parameters, got {type(doc).__name__}")
    if ROS_WILDCARD in doc or any(isinstance(v, Mapping) and ROS_PARAMS in v for v in doc.values()):
        merged: dict[str, Any] = {}
        for node, section in doc.items():
            if not (isinstance(section, Mapping) and ROS_PARAMS in section):
                raise ConfigError(f"{source}: section '{node}' has no '{ROS_PARAMS}' mapping")
            merged.update(_flatten(section[ROS_PARAMS]))
        return merged
    return _flatten(doc)


def yaml_reason(exc: yaml.YAMLError) -> str:
    """A YAML error in one line: what and where (PyYAML's own message spans several lines)."""
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    mark = getattr(exc, "problem_mark", None)
    return f"{problem} at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else problem


def load_yaml_file(p: Path, what: str, error: type[Exception], not_text: Union[str, None] = None) -> Any:
    """The YAML document in file `p` (a `what`: "parameter file", "faults file"): an unreadable file or invalid
    YAML is one `error` line naming the file and the reason (`not_text`: the reason given for a file that cannot
    be decoded, when the exception has no strerror)."""
    try:
        text = p.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f"cannot read {what} {p}: {getattr(exc, 'strerror', None) or not_text or exc}") from None
    try:
        return safe_load(text)
    except yaml.YAMLError as exc:
        raise error(f"{p}: not valid YAML ({yaml_reason(exc)})") from None


def read_yaml(path: Union[str, Path]) -> Params:
    """Read a parameter file (ROS 2 format or plain nested mapping) into flat dotted keys."""
    p = Path(path)
    doc = load_yaml_file(p, "parameter file", ConfigError, "not a text file")
    if doc is None:
        return {}
    return dict(_ros_section(doc, str(p)))


_DEFAULTS: dict[tuple[str, int, int], Params] = {}  # the defaults file read once per process, by (path, mtime, size)


def default_params() -> Params:
    """The paper defaults as a fresh flat dict (a copy the caller may change).

    The file is parsed once per process and again only if it changed on disk: a command line run reads the
    defaults several times (the parser's documented defaults, the merge, the checks), and every node and
    test that builds a scenario reads them."""
    path = defaults_path()
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _DEFAULTS:
        _DEFAULTS.clear()
        _DEFAULTS[key] = read_yaml(path)
    return copy.deepcopy(_DEFAULTS[key])


def _coerce(key: str, value: Any, default: Any) -> Value:
    """Check/convert `value` to the type of `default`; raise ConfigError naming the key otherwise."""
    kind = type(default)
    if kind is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        raise ConfigError(f"{key}: expected true or false, got {value!r}")
    if kind is int:
        if isinstance(value, str):
            try:
                return int(value.strip())
            except ValueError:
                raise ConfigError(f"{key}: expected an integer, got {value!r}") from None
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return int(value)
    if kind is float:
        if isinstance(value, bool):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        try:
            out = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}: expected a number, got {value!r}") from None
        if out != out or out in (float("inf"), float("-inf")):
            raise ConfigError(f"{key}: expected a finite number, got {value!r}")
        return out
    if kind is list:
        if isinstance(value, str):
            try:
                value = safe_load(value if value.strip().startswith("[") else f"[{value}]")
            except yaml.YAMLError as exc:
                raise ConfigError(f"{key}: expected a list of numbers such as [1.0, 2.0], got {value!r} "
                                  f"({yaml_reason(exc)})") from None
        if not isinstance(value, list):
            raise ConfigError(f"{key}: expected a list of numbers, got {value!r}")
        return [_coerce(f"{key}[{i}]", v, 0.0) for i, v in enumerate(value)]
    if kind is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a name, got {value!r}")
        return value
    raise ConfigError(f"{key}: unsupported parameter type {kind.__name__}")  # pragma: no cover


def _parse_scalar(text: str) -> Any:
    """Parse the right-hand side of `key=value`: int, then float (so 1e7 is a number), then YAML."""
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    try:
        return safe_load(text)
    except yaml.YAMLError:
        return text


def merge(base: Params, updates: Mapping[str, Any], source: str) -> Params:
    """Return `base` updated with `updates`; every key must exist in `base` and keep its type."""
    out = dict(base)
    for key, value in updates.items():
        if key not in base:
            close = sorted(k for k in base if k.split(".")[-1] == key.split(".")[-1] or k.startswith(key.split(".")[0] + "."))
            hint = f"; keys in that group: {', '.join(close[:12])}" if close else ""
            raise ConfigError(f"{source}: unknown parameter {key!r}{hint}")
        out[key] = check_value(key, _coerce(key, value, base[key]))
    return out


def check_value(key: str, value: Value) -> Value:
    """`value` (of the key's type) if the descriptor table allows it, else a ConfigError saying what is allowed."""
    d = BY_NAME.get(key)
    if d is None:
        return value
    why = d.check(value)
    if why is None:
        return value
    if d.choices:
        raise ConfigError(f"{key}: {value!r} is not allowed; allowed: {d.allowed()}")
    if d.type == "float[]":
        raise ConfigError(f"{key}: {why}; allowed: {d.allowed()}")
    raise ConfigError(f"{key} {why}, got {value!r}; allowed: {d.allowed()}")


def parse_set(items: list[str]) -> dict[str, Any]:
    """Parse `--set key=value` items into a dict (values parsed as YAML scalars)."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ConfigError(f"--set {item!r}: expected key=value, e.g. --set riser.EI=2e7")
        key, _, text = item.partition("=")
        out[key.strip()] = _parse_scalar(text.strip())
    return out


def config_path(name: str) -> Path:
    """Path of a parameter file installed with the package (config/NAME, e.g. thruster.yaml)."""
    return Path(str(resources.files("riser_core") / "config" / name))


def resolve_file(f: Union[str, Path]) -> Path:
    """A parameter file by path; a bare name that is not a file here (e.g. `thruster.yaml`) is the installed
    parameter file of that name, if there is one (else the path, whose read error names it)."""
    p = Path(f)
    if not p.exists() and p.name == str(f) and config_path(p.name).is_file():
        return config_path(p.name)
    return p


def load_params(files: Sequence[Union[str, Path]] = (), sets: Sequence[str] = (), **overrides: Any) -> Params:
    """Defaults <- each parameter file <- `--set` items <- keyword overrides (dots as '__')."""
    params = default_params()
    for f in files:
        params = merge(params, read_yaml(resolve_file(f)), str(f))
    params = merge(params, parse_set(list(sets)), "--set")
    if overrides:
        params = merge(params, {k.replace("__", "."): v for k, v in overrides.items()}, "override")
    return params


def to_ros_yaml(params: Params) -> str:
    """Render flat params as a ROS 2 parameter file (`/**: ros__parameters:` nested mapping)."""
    tree: dict[str, Any] = {}
    for key, value in params.items():
        node = tree
        *groups, leaf = key.split(".")
        for g in groups:
            node = node.setdefault(g, {})
        node[leaf] = value
    return yaml.safe_dump({ROS_WILDCARD: {ROS_PARAMS: tree}}, sort_keys=False)


def _yaml_scalar(value: Value) -> str:
    """One value as a person writes it: 1.5e+07, 0.001, 20, true, fd, '' ; lists in flow style."""
    if isinstance(value, list):
        return "[" + ", ".join(_yaml_scalar(v) for v in value) + "]"
    if isinstance(value, float):
        text = f"{value:g}"
        if float(text) != value:
            text = repr(value)
        return text if any(c in text for c in ".einf") else text + ".0"
    return yaml.safe_dump(value, default_flow_style=True).strip().removesuffix("...").strip()


def to_template_yaml(params: Params) -> str:
    """A ROS 2 parameter file of `params` with every key commented from the descriptor table: what it is, its
    SI unit, what is allowed, the default (when the value differs), which nodes read it and whether it may be
    changed on the running controller. Read back, it gives `params` again."""
    from .tables.descriptors import descriptor

    defaults = default_params()
    lines = ["# Every parameter of riser-sim and of the ROS nodes, commented from the descriptor table: meaning [unit];",
             "# allowed values; the nodes that read it; 'run-time' = may be changed on the running controller",
             "# (ros2 param set /controller KEY VALUE: in force from the next sample); every other key is read at start.",
             "# Use it as a parameter file (riser-sim run --params FILE, riser-hil --params FILE, --ros-args --params-file FILE);",
             "# keep only the keys you change.",
             f"{ROS_WILDCARD}:", f"  {ROS_PARAMS}:"]
    open_groups: list[str] = []
    for key, value in params.items():
        *groups, leaf = key.split(".")
        common = 0
        while common < min(len(groups), len(open_groups)) and groups[common] == open_groups[common]:
            common += 1
        for depth in range(common, len(groups)):
            lines.append(f"{'  ' * (depth + 2)}{groups[depth]}:")
        open_groups = groups
        indent = "  " * (len(groups) + 2)
        d = descriptor(key)
        was = "" if key not in defaults or defaults[key] == value else f"; default {_yaml_scalar(defaults[key])}"
        lines.append(f"{indent}# {d.description}")
        lines.append(f"{indent}#   {d.allowed()}{was}; read by {', '.join(d.nodes)}{'; run-time' if d.runtime else ''}")
        lines.append(f"{indent}{leaf}: {_yaml_scalar(value)}")
    return "\n".join(lines) + "\n"
