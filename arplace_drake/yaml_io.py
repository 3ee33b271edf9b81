"""YAML configuration files, loaded into dataclasses: parsed once, checked, and named in every error.

A configuration is a dataclass with a comment over each field (a schema, as Drake's
``yaml_load_typed`` takes). :func:`load_yaml` refuses unknown keys, values of the wrong type,
alias bombs, documents nested too deep and keys given twice, naming the file and the key, and
then the schema's own ``validate()`` (NaN, poses that make no physical sense) adds the file's name
to its message.
"""

import dataclasses
import pathlib
import typing
from typing import TypeVar

import yaml

from arplace_drake.errors import ConfigError, shown
from arplace_drake.files import FileError, read_text

# A YAML document may hold at most this many values once its aliases are expanded.
MAX_YAML_NODES = 100_000
# ... nested at most this deep (a configuration needs a few levels; deeper ones overflow parsers).
MAX_YAML_DEPTH = 40


def compose_checked(text: str, what: str):
    """The YAML document's node graph; refuses one that would expand beyond MAX_YAML_NODES values, or repeats a key.

    Refuses YAML whose aliases expand to more than MAX_YAML_NODES values (an alias bomb),
    and mappings with a key given twice (YAML would silently keep the last one).

    The count is taken on the composed node graph, where an alias is a shared node, with
    each node's expanded size computed once: linear in the document, whatever it expands to.
    """
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except RecursionError:
        raise ConfigError(f"{what}: its values are nested more than {MAX_YAML_DEPTH} levels deep") from None
    except yaml.YAMLError as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: not YAML: {msg}") from None
    sizes: dict = {}

    def size(node, depth: int = 0) -> int:
        if id(node) in sizes:
            return sizes[id(node)]
        if depth > MAX_YAML_DEPTH:
            raise ConfigError(
                f"{what}: line {node.start_mark.line + 1}: values are nested more than {MAX_YAML_DEPTH} levels deep"
            )
        sizes[id(node)] = 1  # a node reached again while counting: a cycle
        n = 1
        if isinstance(node, yaml.SequenceNode):
            n += sum(size(c, depth + 1) for c in node.value)
        elif isinstance(node, yaml.MappingNode):
            seen = set()
            for k, v in node.value:
                if isinstance(k, yaml.ScalarNode):
                    if k.value in seen:
                        raise ConfigError(
                            f"{what}: line {k.start_mark.line + 1}: key {shown(k.value)} is given twice in one mapping"
                        )
                    seen.add(k.value)
                n += size(k, depth + 1) + size(v, depth + 1)
        sizes[id(node)] = min(n, MAX_YAML_NODES + 1)
        return sizes[id(node)]

    if root is not None and size(root) > MAX_YAML_NODES:
        raise ConfigError(
            f"{what}: its aliases expand to more than {MAX_YAML_NODES:,} values; "
            f"a configuration is far smaller (an alias bomb?)"
        )
    return root


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader, reading tags as Drake does: ``!Rpy {deg: [...]}`` is ``{"deg": [...], "_tag": "!Rpy"}``."""


def _tagged(loader, suffix, node):
    tag = "!" + suffix
    if not isinstance(node, yaml.MappingNode):
        raise yaml.constructor.ConstructorError(None, None, f"the tag {tag} must mark a mapping", node.start_mark)
    value = loader.construct_mapping(node, deep=True)
    value["_tag"] = tag
    return value


_Loader.add_multi_constructor("!", _tagged)


def plain_data(root, what: str):
    """The plain values (dicts, lists, numbers, strings) of a composed, checked document.

    As Drake's ``yaml_load`` does, keys of the top-level mapping that begin with ``_`` are left
    out, so that anchors and templates can be kept beside the configuration.
    """
    if root is None:
        return {}
    loader = _Loader("")
    try:
        data = loader.construct_document(root)
        return {k: v for k, v in data.items() if not str(k).startswith("_")} if isinstance(data, dict) else data
    except yaml.YAMLError as e:
        msg = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConfigError(f"{what}: not YAML: {msg}") from None
    finally:
        loader.dispose()


T = TypeVar("T")


def load_yaml(
    schema: type[T], path: str | pathlib.Path | None = None, *, data: str | None = None, what: str | None = None
) -> T:
    """Loads a dataclass from a YAML file or string; unknown keys and bad types are errors.

    Args:
        schema: the dataclass type.
        path: a YAML file; or give ``data``.
        data: YAML text.
        what: a name for the input in error messages (defaults to the path).

    The text is parsed once (PyYAML, safe): checked for alias bombs, depth and repeated keys,
    its types checked against the schema (naming the key), then the dataclass is built from
    it as ``pydrake.common.yaml.yaml_load_typed(schema=..., defaults=schema())`` would: keys
    left out keep their defaults, also inside nested dataclasses; lists are replaced whole.

    Raises:
        ConfigError: the file is missing, does not parse, or does not fit the schema.
    """
    what = what or (str(path) if path is not None else schema.__name__)
    if path is not None:
        try:
            text = read_text(path, "YAML file")
        except FileError as e:
            raise ConfigError(str(e)) from None
        if not text.strip():
            raise ConfigError(
                f"{what} is empty; write the {schema.__name__} keys into it, or leave the file out for the defaults"
            )
    else:
        text = data if data is not None else ""
        if not text.strip():
            text = "{}"
    plain = plain_data(compose_checked(text, what), what)
    check_types(schema, plain, what)
    value = typed(schema, plain, schema())
    if hasattr(value, "validate"):
        try:
            value.validate()
        except ConfigError as e:
            raise ConfigError(f"{what}: {e}") from None
    return value


def check_types(schema, data, what: str, where: str = "") -> None:
    """Refuses data whose structure or types do not fit a dataclass, naming the key.

    Refuses data (from YAML or JSON) whose structure or types do not fit the dataclass,
    naming the key; pydrake's own messages for a list where a mapping belongs name only the
    value, and a string where a number belongs passes JSON.

    Args:
        schema: the dataclass type.
        data: the plain data (dicts, lists, numbers, strings).
        what: the input's name (a file) for messages.
        where: the key path so far.
    """
    if not isinstance(data, dict):
        keys = ", ".join(f.name for f in dataclasses.fields(schema))
        raise ConfigError(f"{what}: {where or 'the document'} must be a mapping with keys {keys}, not {shown(data)}")
    hints = typing.get_type_hints(schema)
    names = {f.name for f in dataclasses.fields(schema)}
    for key, value in data.items():
        here = f"{where}.{key}" if where else str(key)
        if key not in names:
            raise ConfigError(f"{what}: unknown key {shown(here)} (known: {', '.join(sorted(names))})")
        _check_value(hints[key], value, what, here)


def _check_value(t, value, what: str, here: str) -> None:
    origin = typing.get_origin(t)
    if dataclasses.is_dataclass(t):
        check_types(t, value, what, here)
    elif t is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{what}: {here} must be true or false, not {shown(value)}")
    elif t is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{what}: {here} must be an integer, not {shown(value)}")
    elif t is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{what}: {here} must be a number, not {shown(value)}")
    elif t is str:
        if not isinstance(value, str):
            raise ConfigError(f"{what}: {here} must be a string, not {shown(value)}")
    elif origin is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{what}: {here} must be a mapping, not {shown(value)}")
        key_type, item = typing.get_args(t) or (typing.Any, typing.Any)
        for k, v in value.items():
            _check_value(key_type, k, what, f"{here} key")
            _check_value(item, v, what, f"{here}.{k}")
    elif origin in (list, tuple):
        if not isinstance(value, list):
            raise ConfigError(f"{what}: {here} must be a list, not {shown(value)}")
        (item,) = typing.get_args(t)[:1] or (typing.Any,)
        for i, v in enumerate(value):
            _check_value(item, v, what, f"{here}[{i}]")


def typed(schema, data: dict, default):
    """A dataclass of ``schema`` from plain data that :func:`check_types` accepted, over ``default``."""
    hints = typing.get_type_hints(schema)
    changes = {}
    for key, value in data.items():
        changes[key] = _typed_value(hints[key], value, getattr(default, key))
    return dataclasses.replace(default, **changes)


def _typed_value(t, value, default):
    origin = typing.get_origin(t)
    if dataclasses.is_dataclass(t):
        return typed(t, value, default if default is not None else t())
    if t is float:
        return float(value)
    if origin is dict:
        _, item = typing.get_args(t) or (typing.Any, typing.Any)
        return {k: _typed_value(item, v, None) for k, v in value.items()}
    if origin in (list, tuple):
        (item,) = typing.get_args(t)[:1] or (typing.Any,)
        items = [_typed_value(item, v, None) for v in value]
        return tuple(items) if origin is tuple else items
    return value
