"""YAML loading of the project's frozen, validating parameter dataclasses and scenarios.

Parameters and scenarios here are frozen dataclasses that validate in ``__post_init__``:
a system's parameters cannot change under it, and a default instance can serve as a
function's default argument. Drake's own configs inside a scenario (``MultibodyPlantConfig``,
``SimulatorConfig``, ``VisualizationConfig``) stay Drake's mutable classes.

``pydrake.common.yaml.yaml_load_typed`` fills a schema object field by field with
``setattr``, which a frozen dataclass refuses, and it knows lists but not tuples. Drake's
own choice is mutable dataclasses validated where they are used; that would spread the
checks over every consumer and lose the frozen defaults, so this module keeps frozen
classes and pays with one mechanism, here: ``LoadConfig`` parses into a plain mirror of the
schema (same fields and defaults, tuples read as lists) with ``yaml_load_typed`` and builds
the real object from it, which runs the validation.

Before that, the YAML text is checked against the schema, so that a mistake is reported
where it sits: an unknown field names its section and the nearest field (``unknown field
gate.c_1 (did you mean gate.c1?)``), a value of the wrong kind names its field, malformed
YAML gives the line, and a value out of range raises the class's own message prefixed with
its section (``gate.z_lim must be > 0, got 0.0``). All of these are ``ConfigError``, a
ValueError.
"""

import copy
import dataclasses as dc
import difflib
import functools
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

_UNIONS = (typing.Union, types.UnionType)


class ConfigError(ValueError):
    """A parameter file or override that cannot be loaded: unknown field, wrong kind of
    value, value out of range, malformed YAML or a missing file. The message names where."""


@functools.lru_cache(maxsize=None)
def _mirror(schema):
    """A mutable dataclass with ``schema``'s fields and defaults, without validation. The
    defaults matter for an item of a list of dataclasses (``faults: [{type: nan}]``), which
    ``yaml_load_typed`` builds from the mirror's own defaults; a field without a default
    defaults to None (and the schema then names it)."""
    fields = []
    for f in dc.fields(schema):
        if not f.init:
            continue
        if f.default is not dc.MISSING:
            default = _to_mirror(f.default, f.type)
        elif f.default_factory is not dc.MISSING:
            default = _to_mirror(f.default_factory(), f.type)
        else:
            default = None
        if isinstance(default, (list, dict)) or dc.is_dataclass(default):
            field = dc.field(default_factory=functools.partial(copy.deepcopy, default))
        else:
            field = dc.field(default=default)
        fields.append((f.name, _mirror_type(f.type), field))
    return dc.make_dataclass(f"_{schema.__name__}Yaml", fields)


def _mirror_type(t):
    if dc.is_dataclass(t):
        return _mirror(t)
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if origin in (tuple, typing.Tuple):
        items = [a for a in args if a is not Ellipsis]
        return typing.List[_mirror_type(items[0])] if items else list
    if origin in (list, typing.List):
        return typing.List[_mirror_type(args[0])]
    if origin in (dict, typing.Dict):
        return typing.Dict[args[0], _mirror_type(args[1])]
    if origin in _UNIONS:
        return typing.Union[tuple(_mirror_type(a) for a in args)]
    return t


def _to_mirror(value, t):
    if dc.is_dataclass(t) and value is not None:
        mirror = _mirror(t)
        return mirror(**{f.name: _to_mirror(getattr(value, f.name), f.type) for f in dc.fields(t) if f.init})
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if origin in _UNIONS and value is not None:
        for a in args:
            if dc.is_dataclass(a) and isinstance(value, a):
                return _to_mirror(value, a)
        return value
    if isinstance(value, tuple):
        return list(value)
    if origin in (list, typing.List) and value is not None:
        return [_to_mirror(v, args[0]) for v in value]
    return value


def _from_mirror(value, t, path=""):
    if dc.is_dataclass(t) and value is not None:
        kwargs = {
            f.name: _from_mirror(getattr(value, f.name), f.type, f"{path}{f.name}.")
            for f in dc.fields(t)
            if f.init
        }
        try:
            return t(**kwargs)
        except ConfigError:
            raise
        except (ValueError, TypeError) as e:
            raise ConfigError(_in_section(path, str(e), t)) from e
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if origin in _UNIONS and value is not None:
        for a in args:
            if dc.is_dataclass(a) and type(value).__name__ == f"_{a.__name__}Yaml":
                return _from_mirror(value, a, path)
        return value
    if origin in (tuple, typing.Tuple) and value is not None:
        items = [a for a in args if a is not Ellipsis]
        if len(items) == 1:  # Tuple[T, ...]: each item converted, e.g. a tuple of dataclasses
            return tuple(_from_mirror(v, items[0], f"{path[:-1]}[{i}].") for i, v in enumerate(value))
        return tuple(value)
    if origin in (list, typing.List) and value is not None:
        return [_from_mirror(v, args[0], f"{path[:-1]}[{i}].") for i, v in enumerate(value)]
    return value


def _in_section(path: str, message: str, schema) -> str:
    """``message`` of a validation error in section ``path`` ("gate.") with the field it
    names qualified: "z_lim must be > 0" -> "gate.z_lim must be > 0"."""
    if not path:
        return message
    names = {f.name for f in dc.fields(schema)}
    head = re.match(r"[A-Za-z_][A-Za-z0-9_]*", message)
    if head and head.group(0) in names:
        return path + message
    return f"{path[:-1]}: {message}"


def _fields(t) -> typing.Optional[dict]:
    """Field name -> type of a dataclass or of a Drake config class (``__fields__``)."""
    if dc.is_dataclass(t):
        return {f.name: f.type for f in dc.fields(t) if f.init}
    fields = getattr(t, "__fields__", None)
    if isinstance(fields, (list, tuple)) and all(hasattr(f, "name") for f in fields):
        return {f.name: f.type for f in fields}
    return None


def _strip_optional(t):
    if typing.get_origin(t) in _UNIONS:
        args = [a for a in typing.get_args(t) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
        return t, True
    return t, False


def _kind_error(where: str, node, expected: str) -> ConfigError:
    return ConfigError(f"{where} must be {expected}, got {node!r}")


def _check_node(node, t, where: str) -> None:
    """Raises ConfigError where the parsed YAML ``node`` does not fit type ``t``."""
    t, optional = _strip_optional(t)
    if node is None:
        if optional or _fields(t) is not None:
            return
        raise _kind_error(where, node, f"a value of type {getattr(t, '__name__', t)}")
    fields = _fields(t)
    if fields is not None:
        if not isinstance(node, dict):
            raise _kind_error(where, node, "a mapping of fields")
        prefix = f"{where}." if where else ""
        for key, value in node.items():
            if key not in fields:
                near = difflib.get_close_matches(str(key), list(fields), n=1, cutoff=0.6)
                hint = f" (did you mean {prefix}{near[0]}?)" if near else ""
                known = ", ".join(fields)
                section = where or "the top level"
                raise ConfigError(f"unknown field {prefix}{key}{hint}; {section} has: {known}")
            _check_node(value, fields[key], f"{prefix}{key}")
        return
    origin, args = typing.get_origin(t), typing.get_args(t)
    if origin in (list, tuple, typing.List, typing.Tuple):
        if not isinstance(node, list):
            raise _kind_error(where, node, "a list")
        items = [a for a in args if a is not Ellipsis]
        if origin in (tuple, typing.Tuple) and len(items) > 1 and Ellipsis not in args:
            if len(node) != len(items):
                raise ConfigError(f"{where} must have {len(items)} entries, got {len(node)}: {node!r}")
        for i, item in enumerate(node):
            item_type = items[i] if len(items) > 1 else (items[0] if items else typing.Any)
            _check_node(item, item_type, f"{where}[{i}]")
        return
    if origin in (dict, typing.Dict):
        if not isinstance(node, dict):
            raise _kind_error(where, node, "a mapping")
        for key, value in node.items():
            _check_node(value, args[1] if args else typing.Any, f"{where}.{key}")
        return
    if t is bool and not isinstance(node, bool):
        raise _kind_error(where, node, "true or false")
    if t is int and (isinstance(node, bool) or not isinstance(node, int)):
        raise _kind_error(where, node, "an integer")
    if t is float and (isinstance(node, bool) or not isinstance(node, (int, float))):
        raise _kind_error(where, node, "a number")
    if t is str and not isinstance(node, str):
        raise _kind_error(where, node, "a string")


class _Yaml12Loader(yaml.SafeLoader):
    """PyYAML's safe loader reading floats as YAML 1.2 and Drake's parser do (``1.0e6``
    and ``1e-3`` are numbers; YAML 1.1 reads them as strings)."""


_Yaml12Loader.yaml_implicit_resolvers = {
    key: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:float"]
    for key, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Yaml12Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
        |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _parse(kind: str, source, schema, child_name):
    """The YAML document of ``source`` (a file name or text), checked against ``schema``;
    None when it holds nothing (an empty file or override means no change)."""
    if kind == "filename":
        path = Path(source)
        if path.is_dir():
            raise ConfigError(f"scenario file {path} is a directory, not a YAML file")
        if not path.is_file():
            raise ConfigError(f"scenario file not found: {path}")
        text, label = path.read_text(encoding="utf-8"), str(path)
    else:
        text, label = source, "the override text"
    try:
        node = yaml.load(text, Loader=_Yaml12Loader)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise ConfigError(f"malformed YAML in {label}{where}: {problem}") from None
    if child_name is not None and isinstance(node, dict):
        node = node.get(child_name)
    if node is None:
        return None
    if not isinstance(node, dict):
        what = f"{label}" if kind == "filename" else "the override text"
        raise ConfigError(
            f"the scenario in {what} must be a mapping of fields (name: value), got {node!r}"[:300]
        )
    _check_node(node, schema, "")
    return text


def LoadConfig(schema, filename=None, data: str | None = None, child_name=None, defaults=None):
    """Loads a frozen dataclass ``schema`` from YAML: ``filename`` first, then ``data``.

    Args:
        schema: the dataclass type (e.g. RdmpParams, or an experiment's Scenario).
        filename: a YAML file, or None.
        data: a YAML string applied on top of the file (an override), or None.
        child_name: the key of the YAML document's child to read, or None for the top.
        defaults: the starting object; None takes ``schema()``, the paper's values.

    Returns:
        A validated ``schema`` instance; fields the YAML leaves out keep their defaults.

    Raises:
        ConfigError: the file is missing, the YAML is malformed, a field is unknown or of
            the wrong kind, or a value is out of its range; the message names the field
            with its section (``gate.c1``).
    """
    if not dc.is_dataclass(schema):
        raise ValueError(f"schema must be a dataclass type, got {schema!r}")
    mirror = _mirror(schema)
    result = _to_mirror(schema() if defaults is None else defaults, schema)
    for kind, source in (("filename", filename), ("data", data)):
        if source is None:
            continue
        text = _parse(kind, source, schema, child_name)
        if text is None:
            continue
        try:
            result = yaml_load_typed(schema=mirror, child_name=child_name, defaults=result, data=text)
        except (RuntimeError, ValueError) as e:
            raise ConfigError(f"cannot load {kind} {source if kind == 'filename' else ''}: {e}") from e
    return _from_mirror(result, schema)


def ConfigToYaml(value) -> str:
    """The YAML text of a parameter dataclass or scenario, every field written out; loading
    it with ``LoadConfig`` gives an equal object (``yaml_dump_typed`` of its mirror)."""
    if not dc.is_dataclass(value) or isinstance(value, type):
        raise ValueError(f"value must be a dataclass instance, got {value!r}")
    return yaml_dump_typed(_to_mirror(value, type(value)))
