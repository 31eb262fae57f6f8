"""``--set KEY=V1,V2,...``: dotted scene paths, their values, and the grid of combinations.

A key is a dotted path into the scene schema (:mod:`follower.scene_spec`), with ``[i]`` for
list items: ``follow.controller.distance_pid.kp``, ``passers_by[0].path.speed_mps``. Values
are YAML scalars or flow collections separated by commas at the top level
(``--set follow.vfh.sector_deg=10,15`` or ``--set robot.start_xy_m=[0,0],[1,0]``).
Derived fields (:data:`follower.scene_spec.DERIVED_FIELDS`) cannot be set. Every problem
raises :class:`follower.errors.UserError` with one line.
"""

import dataclasses
import itertools
import re
import types
import typing

import yaml

from follower.errors import UserError
from follower.scene_spec import DERIVED_FIELDS, Scene

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def _split_values(text: str) -> list[str]:
    """Splits on commas outside brackets and braces."""
    parts, depth, current = [], 0, ""
    for char in text:
        if char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        if char == "," and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += char
    parts.append(current)
    return [p.strip() for p in parts]


def _path(key: str) -> list[str | int]:
    """``a.b[2].c`` -> ["a", "b", 2, "c"]."""
    steps: list[str | int] = []
    for part in key.split("."):
        match = _PART.match(part)
        if not match:
            raise UserError(f"--set {key}: {part!r} is not a field name")
        steps.append(match.group(1))
        steps += [int(i) for i in re.findall(r"\[(\d+)\]", match.group(2))]
    return steps


def _check_key(key: str) -> None:
    """Raises UserError unless ``key`` names a settable field of the scene schema."""
    schema: object = Scene
    for step in _path(key):
        origin = typing.get_origin(schema)
        if origin in (typing.Union, types.UnionType):
            schema = next(a for a in typing.get_args(schema) if a is not type(None))
            origin = typing.get_origin(schema)
        if isinstance(step, int):
            if origin is not list:
                raise UserError(f"--set {key}: [{step}] indexes something that is not a list")
            (schema,) = typing.get_args(schema)
            continue
        if not dataclasses.is_dataclass(schema):
            raise UserError(f"--set {key}: {step!r} is inside a value, not a field")
        hints = typing.get_type_hints(schema)
        if step not in hints:
            raise UserError(f"--set {key}: unknown field {step!r} of {schema.__name__} "
                            f"(known: {', '.join(hints)})")
        schema = hints[step]
    plain = re.sub(r"\[\d+\]", "", key)
    if plain in DERIVED_FIELDS:
        raise UserError(f"--set {key}: is not set in a scene: the diagram derives it from "
                        f"{DERIVED_FIELDS[plain]}")


def parse_set(option: str) -> tuple[str, list]:
    """``KEY=V1,V2`` -> (KEY, [v1, v2]) with the values parsed as YAML."""
    key, sep, values = option.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise UserError(f"--set {option}: expected KEY=V1,V2,... (e.g. "
                        "follow.controller.distance_pid.kp=0.8,1.0)")
    _check_key(key)
    parsed = []
    for text in _split_values(values):
        try:
            parsed.append(yaml.safe_load(text) if text else None)
        except yaml.YAMLError:
            raise UserError(f"--set {key}: {text!r} is not a YAML value") from None
    return key, parsed


def combinations(sets: list[tuple[str, list]]) -> list[dict]:
    """Every combination of the ``--set`` values, in order (one empty dict for none)."""
    if len({key for key, _ in sets}) != len(sets):
        raise UserError("--set: a key is given twice")
    keys = [key for key, _ in sets]
    return [dict(zip(keys, values, strict=True))
            for values in itertools.product(*(values for _, values in sets))]


def apply_overrides(data: dict, overrides: dict) -> dict:
    """Sets each dotted key in a scene's YAML data (a copy); missing mappings are made."""
    import copy

    data = copy.deepcopy(data)
    for key, value in overrides.items():
        node = data
        steps = _path(key)
        for step, following in zip(steps[:-1], steps[1:], strict=True):
            if isinstance(step, int):
                if not isinstance(node, list) or step >= len(node):
                    raise UserError(f"--set {key}: the scene has no item [{step}] there")
                node = node[step]
            else:
                if node.get(step) is None:
                    node[step] = [] if isinstance(following, int) else {}
                node = node[step]
        last = steps[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise UserError(f"--set {key}: the scene has no item [{last}]")
        node[last] = value
    return data
