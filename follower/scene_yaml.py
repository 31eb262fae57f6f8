"""Reading a scene's YAML text, bounded, and checking it node by node against the schema.

The first half of :mod:`follower.scene` (which validates the values and builds the scene):
the text is UTF-8 of at most :data:`MAX_SCENE_BYTES` (:func:`decode_scene`), composed by
PyYAML (what Drake's loader uses) under :data:`MAX_SCENE_DEPTH` and :data:`MAX_SCENE_NODES`
(aliases and merge keys counted as what they expand to), and each node is checked once
against the :mod:`follower.scene_spec` dataclasses (:func:`_check_node`), recording the line
of every dotted field for the messages. Scalars are accepted exactly as Drake's
``yaml_load_typed`` converts them (:func:`drake_scalar`). Every problem raises
:class:`follower.errors.UserError`, one line: ``file:line: field: message``.
"""

import dataclasses
import types
import typing

import yaml

from follower.errors import UserError, one_line
from follower.scene_spec import DERIVED_FIELDS

MAX_SCENE_BYTES = 2 * 1024 * 1024
"""Largest scene file [bytes] (2 MiB: ~80 000 timed samples; a file this size loads in
seconds, PyYAML reads ~1 MB/s)."""
MAX_SCENE_NODES = 200_000
"""Most YAML nodes a scene may have once its aliases and merge keys are expanded (what the
loader builds; a "billion laughs" file is a few lines of aliases)."""
MAX_SCENE_DEPTH = 32
"""Deepest nesting of mappings and sequences (the schema's deepest field is 7 levels)."""


def decode_scene(data: bytes, filename: str) -> str:
    """The text of a scene file's bytes: UTF-8 (with or without a byte-order mark).

    Raises:
        UserError: binary data (a NUL byte), UTF-16/32, or bytes that are not UTF-8 (e.g.
            Latin-1), naming the line of the first bad byte.
    """
    def line_of(offset: int) -> int:
        return data[:offset].count(b"\n") + 1

    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise UserError(f"{filename}:1: the scene file is UTF-16 or UTF-32 text: save it as "
                        "UTF-8")
    if b"\x00" in data:
        line = line_of(data.index(b"\x00"))
        raise UserError(f"{filename}:{line}: a binary file (NUL byte), not a YAML scene")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        bad = data[error.start]
        raise UserError(f"{filename}:{line_of(error.start)}: not UTF-8 text (byte 0x{bad:02x}): "
                        "save the scene as UTF-8") from None


class _LimitExceeded(Exception):
    def __init__(self, mark, message: str):
        super().__init__(message)
        self.mark, self.message = mark, message


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader (what Drake's ``yaml_load_typed`` parses with) composing nodes
    under :data:`MAX_SCENE_DEPTH` and :data:`MAX_SCENE_NODES`.

    Each node counts once, and an alias counts as the whole subtree it names (a merge key
    ``<<: *anchor`` too), so the count is the size of what the loader will build; the
    sizes of anchored subtrees are remembered, so counting costs one pass over the text.
    """

    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0
        self._expanded = 0
        self._subtree_size: dict[int, int] = {}

    def _count(self, nodes: int, mark) -> None:
        self._expanded += nodes
        if self._expanded > MAX_SCENE_NODES:
            raise _LimitExceeded(mark, f"aliases expand the scene to more than "
                                 f"{MAX_SCENE_NODES} YAML nodes")

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            node = self.anchors.get(event.anchor)
            if node is not None:
                self._count(self._subtree_size.get(id(node), 1), event.start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_SCENE_DEPTH:
            raise _LimitExceeded(event.start_mark, f"mappings and lists nested deeper than "
                                 f"{MAX_SCENE_DEPTH} levels")
        before = self._expanded
        self._count(1, event.start_mark)
        node = super().compose_node(parent, index)
        self._depth -= 1
        self._subtree_size[id(node)] = self._expanded - before
        return node


def _check_depth(text: str, filename: str) -> None:
    """Rejects nesting deeper than :data:`MAX_SCENE_DEPTH` with libyaml's C parser before
    PyYAML's own scanner sees it (that one costs O(depth) per token in deep flow nesting:
    seconds for 5000 brackets). A syntax error here is left to :func:`_compose` to report."""
    if not getattr(yaml, "__with_libyaml__", False):
        return
    depth = 0
    opening = (yaml.MappingStartEvent, yaml.SequenceStartEvent)
    closing = (yaml.MappingEndEvent, yaml.SequenceEndEvent)
    try:
        for event in yaml.parse(text, Loader=yaml.CSafeLoader):
            if isinstance(event, opening):
                depth += 1
                if depth > MAX_SCENE_DEPTH:
                    raise UserError(f"{_where(filename, event.start_mark.line + 1)}: mappings "
                                    f"and lists nested deeper than {MAX_SCENE_DEPTH} levels")
            elif isinstance(event, closing):
                depth -= 1
    except yaml.YAMLError as error:
        # libyaml's scanner runs ahead of its parser and stops at its own limit (1000 flow
        # levels) before this loop sees level 33; any other syntax error is _compose's.
        if "max depth" in str(error) or "flow level" in str(error):
            mark = getattr(error, "problem_mark", None) or getattr(error, "context_mark", None)
            line = mark.line + 1 if mark is not None else None
            raise UserError(f"{_where(filename, line)}: mappings and lists nested deeper "
                            f"than {MAX_SCENE_DEPTH} levels") from None


def _compose(text: str, filename: str):
    """The YAML node graph of ``text`` (None for an empty document), within the limits."""
    _check_depth(text, filename)
    loader = None
    try:
        loader = _BoundedLoader(text)  # checks that every character is printable
        return loader.get_single_node()
    except _LimitExceeded as error:
        raise UserError(f"{_where(filename, error.mark.line + 1)}: {error.message}") from None
    except yaml.reader.ReaderError as error:  # a control character
        line = text[:error.position].count("\n") + 1
        raise UserError(f"{_where(filename, line)}: YAML syntax error: character "
                        f"#x{error.character:04x} is not allowed in YAML") from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        line = mark.line + 1 if mark is not None else None
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise UserError(f"{_where(filename, line)}: YAML syntax error: {problem}") from None
    finally:
        if loader is not None:
            loader.dispose()


def _where(filename: str, line: int | None) -> str:
    return f"{filename}:{line}" if line is not None else filename


def _fail(filename: str, lines: dict[str, int], field_path: str, message: str) -> typing.NoReturn:
    line = lines.get(field_path)
    probe = field_path
    while line is None and probe:
        probe = probe.rpartition(".")[0] if "." in probe else ""
        line = lines.get(probe)
    text = f"{_where(filename, line)}: {field_path}: {message}"
    # One line whatever the input: a key or value may hold line breaks (found by fuzzing).
    raise UserError(one_line(text))


_SCALARS = {float: "a number", int: "an integer", str: "a string", bool: "true or false"}
_CONSTRUCTOR = yaml.constructor.SafeConstructor()
_STANDARD_TAG = "tag:yaml.org,2002:"
MAX_INTEGER = 2**53
"""Largest integer magnitude in a scene (exact as a float); each field has its own range."""


def drake_scalar(value, schema):
    """``value`` (as PyYAML's SafeLoader reads a plain scalar) as Drake's
    ``yaml_load_typed`` converts it into a field of type ``schema``, or None if Drake
    rejects it (mirrors ``pydrake.common.yaml._convert_yaml_primitive_to_schema_type``).

    So a scene accepts exactly what Drake accepts: besides YAML 1.1 numbers, strings that
    Python's ``float()`` / ``int()`` read (``1e-2``, ``2.0e1``, ``'12.5'``: YAML 1.2 numbers),
    whole floats into integers (``7.0``), and only ``true`` / ``false`` spelled out as strings
    into booleans. Whether the number is finite and in range is checked afterwards.
    """
    kind = type(value)
    if kind is schema:
        return value
    if kind is int and schema is float:
        return float(value) if abs(value) <= MAX_INTEGER else None
    if kind is float and schema is int:
        return int(value) if value.is_integer() else None
    if kind is str and schema in (float, int):
        try:
            return schema(value)
        except ValueError:
            return None
    if kind is str and schema is bool:
        return {"true": True, "false": False}.get(value)
    return None


def _check_node(node, schema, path: str, filename: str, lines: dict[str, int],
                done: set) -> None:
    """Checks a composed YAML node against a type from the schema; records field lines.

    Every (node, schema) pair is checked once (``done``): an alias or a merge key naming a
    node already checked costs nothing, so the work is linear in the file, however the
    aliases nest. (Pairs under a derived field's parents also key on the path, whose
    derived fields differ.)
    """
    lines[path] = node.start_mark.line + 1
    key = (id(node), schema, path if any(d.startswith(path) for d in DERIVED_FIELDS) else None)
    if key in done:
        return
    done.add(key)
    origin = typing.get_origin(schema)
    if origin in (typing.Union, types.UnionType):
        options = [a for a in typing.get_args(schema) if a is not type(None)]
        if isinstance(node, yaml.ScalarNode) and node.tag.endswith(":null"):
            return
        return _check_node(node, options[0], path, filename, lines, done)
    if not node.tag.startswith(_STANDARD_TAG):
        _fail(filename, lines, path or "<top>", f"YAML tags such as {node.tag!r} are not used "
              "in scenes")
    if dataclasses.is_dataclass(schema):
        if not isinstance(node, yaml.MappingNode):
            _fail(filename, lines, path or "<top>",
                  f"expected a mapping of {schema.__name__} fields")
        fields = {f.name: f for f in dataclasses.fields(schema)}
        hints = typing.get_type_hints(schema)
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":  # `<<: *anchor` (scene variants)
                merged = value_node.value if isinstance(value_node, yaml.SequenceNode) \
                    else [value_node]
                for m in merged:
                    _check_node(m, schema, path, filename, lines, done)
                continue
            if not isinstance(key_node, yaml.ScalarNode):
                _fail(filename, lines, path or "<top>", "a field name must be a plain word")
            key = key_node.value
            child = f"{path}.{key}" if path else key
            lines[child] = key_node.start_mark.line + 1
            if key not in fields:
                known = ", ".join(f for f in fields if f"{path}.{f}" not in DERIVED_FIELDS)
                _fail(filename, lines, child,
                      f"unknown field of {schema.__name__} (known: {known})")
            if child in DERIVED_FIELDS:
                _fail(filename, lines, child, f"is not set in a scene: the diagram derives "
                      f"it from {DERIVED_FIELDS[child]}")
            _check_node(value_node, hints[key], child, filename, lines, done)
        return
    if origin is list:
        (item_type,) = typing.get_args(schema)
        if not isinstance(node, yaml.SequenceNode):
            _fail(filename, lines, path, "expected a list")
        for i, item in enumerate(node.value):
            _check_node(item, item_type, f"{path}[{i}]", filename, lines, done)
        return
    if schema in _SCALARS:
        if not isinstance(node, yaml.ScalarNode):
            _fail(filename, lines, path, f"expected {_SCALARS[schema]}")
        try:
            value = _CONSTRUCTOR.construct_object(node)
        except (yaml.YAMLError, ValueError, OverflowError):
            value = None
        converted = drake_scalar(value, schema) if value is not None else None
        if converted is None:
            _fail(filename, lines, path, f"expected {_SCALARS[schema]}, got {node.value!r}")
        if schema is int and abs(converted) > MAX_INTEGER:
            _fail(filename, lines, path, f"{node.value} is out of range for an integer")
        return
    raise TypeError(f"scene schema type {schema!r} at {path} is not supported")
