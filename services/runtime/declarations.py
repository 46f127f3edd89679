"""The one loader for agent declarations (scenarios/<name>.toml).

Each module's section is turned into that module's parameter dataclass. Unknown
keys and wrong types stop start-up with the file, the key and what was expected,
unlike a loader that warns and returns null to fail later at run time.
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from .paths import SCENARIOS

T = TypeVar("T")


class DeclarationError(ValueError):
    """An agent declaration that does not fit its module's parameters."""


def read(path: Path, _seen: tuple[Path, ...] = ()) -> dict[str, Any]:
    """Parse a declaration file; a syntax error names the file.

    ``[agent] extends = "other"`` takes scenarios/other.toml first and lays this file
    over it, key by key within each module's table (arrays are replaced whole), so a
    variant of a scenario says only what differs.
    """
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise DeclarationError(f"{path}: no such declaration file") from None
    except tomllib.TOMLDecodeError as exc:
        raise DeclarationError(f"{path}: not valid TOML: {exc}") from None
    _world_beside(raw, path)
    base_name = raw.get("agent", {}).get("extends") if isinstance(raw.get("agent"), dict) else None
    if base_name is None:
        return raw
    if not isinstance(base_name, str):
        raise DeclarationError(f"{path}: agent.extends: expected a scenario name, got {base_name!r}")
    base_path = path.with_name(f"{base_name}.toml")
    if not base_path.is_file():  # a variant written elsewhere (an experiment's) extends a shipped scenario
        base_path = SCENARIOS / f"{base_name}.toml"
    if base_path in (*_seen, path):
        raise DeclarationError(f"{path}: agent.extends: {base_name!r} extends itself in a cycle")
    return overlay(read(base_path, (*_seen, path)), raw)


def _world_beside(raw: dict[str, Any], path: Path) -> None:
    """A declaration outside the checkout may name a world file beside it: `sim.world` becomes its full path.

    A name with no such file beside the declaration stays a world of sim/worlds (the shipped ones).
    """
    sim = raw.get("sim")
    world = sim.get("world") if isinstance(sim, dict) else None
    if isinstance(world, str) and path.parent.resolve() != SCENARIOS.resolve():
        beside = path.parent / world
        if beside.is_file():
            sim["world"] = str(beside.resolve())


def overlay(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """`top` over `base`: tables merge recursively, anything else is replaced."""
    merged = dict(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = overlay(merged[key], value)
        else:
            merged[key] = value
    return merged


def _describe(kind: Any) -> str:
    origin = typing.get_origin(kind)
    if dataclasses.is_dataclass(kind):
        return "a table"
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(kind))
    if origin in (list, tuple):
        return "an array"
    if origin is dict:
        return "a table"
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_describe(a) for a in typing.get_args(kind))
    return {int: "an integer", float: "a number", str: "a string", bool: "true or false"}.get(kind, str(kind))


def _mismatch(value: Any, kind: Any, where: str, path: Path) -> DeclarationError:
    return DeclarationError(f"{path}: {where}: expected {_describe(kind)}, got {value!r}")


def _convert(value: Any, kind: Any, where: str, path: Path) -> Any:
    """Check one value against a type hint and build it; raise naming `where`."""
    origin = typing.get_origin(kind)
    if kind is Any:
        return value
    if dataclasses.is_dataclass(kind):
        if not isinstance(value, dict):
            raise _mismatch(value, kind, where, path)
        return build(kind, value, path, where)
    if origin is typing.Literal:
        if not any(type(value) is type(a) and value == a for a in typing.get_args(kind)):
            raise _mismatch(value, kind, where, path)
        return value
    if origin in (typing.Union, types.UnionType):
        return _union(value, kind, where, path)
    if origin in (list, tuple, dict):
        return _container(value, kind, origin, where, path)
    return _scalar(value, kind, where, path)


def _union(value: Any, kind: Any, where: str, path: Path) -> Any:
    """The first option of a union the value fits (None only for an explicit None)."""
    for option in typing.get_args(kind):
        if option is type(None) and value is None:
            return None
        try:
            return _convert(value, option, where, path)
        except DeclarationError:
            continue
    raise _mismatch(value, kind, where, path)


def _container(value: Any, kind: Any, origin: Any, where: str, path: Path) -> Any:
    """A TOML array as a list, a tuple of fixed or any length; a TOML table as a dict; item by item."""
    args = typing.get_args(kind)
    if origin is tuple and args and args[-1] is not Ellipsis:
        if not isinstance(value, list) or len(value) != len(args):
            raise DeclarationError(f"{path}: {where}: expected an array of {len(args)} items, got {value!r}")
        return tuple(_convert(v, a, f"{where}[{i}]", path) for i, (v, a) in enumerate(zip(value, args, strict=True)))
    if origin is dict:
        if not isinstance(value, dict):
            raise _mismatch(value, kind, where, path)
        _, item = args or (str, Any)
        return {k: _convert(v, item, f"{where}.{k}", path) for k, v in value.items()}
    if not isinstance(value, list):
        raise _mismatch(value, kind, where, path)
    item = args[0] if args else Any
    items = [_convert(v, item, f"{where}[{i}]", path) for i, v in enumerate(value)]
    return items if origin is list else tuple(items)


#: What a TOML value must be to stand for each scalar type (a bool is no number here).
_SCALARS: dict[type, typing.Callable[[Any], bool]] = {
    bool: lambda v: isinstance(v, bool),
    int: lambda v: isinstance(v, int) and not isinstance(v, bool),
    float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
    str: lambda v: isinstance(v, str),
}


def _scalar(value: Any, kind: Any, where: str, path: Path) -> Any:
    if kind not in _SCALARS:
        raise TypeError(f"unsupported parameter type {kind!r} at {where}")
    if not _SCALARS[kind](value):
        raise _mismatch(value, kind, where, path)
    return float(value) if kind is float else value


def build(cls: type[T], table: dict[str, Any], path: Path, where: str) -> T:
    """Build a parameter dataclass from a table, checking every key and type.

    After construction, the dataclass's own ``check()`` (if any) may reject values
    whose meaning depends on other fields; its message is prefixed with the file.
    """
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(table) - set(fields))
    if unknown:
        raise DeclarationError(
            f"{path}: {where}.{unknown[0]}: unknown key; expected one of {', '.join(sorted(fields))}"
        )
    kwargs = {name: _convert(value, hints[name], f"{where}.{name}", path) for name, value in table.items()}
    try:
        params = cls(**kwargs)
    except TypeError as exc:
        raise DeclarationError(f"{path}: [{where}]: {exc}") from None
    check = getattr(params, "check", None)
    if callable(check):
        try:
            check()
        except ValueError as exc:
            raise DeclarationError(f"{path}: {where}.{exc}") from None
    return params


def section(path: Path, name: str, cls: type[T]) -> T:
    """One module's parameters from a declaration file (a missing section means defaults)."""
    table = read(path).get(name, {})
    if not isinstance(table, dict):
        raise DeclarationError(f"{path}: [{name}]: expected a table")
    return build(cls, table, path, name)


def check_unique(items: list[Any], where: str, attr: str = "id") -> set[str]:
    """Raise ValueError("<where>[i].<attr>: ...") at the first repeated id; return the ids."""
    seen: set[str] = set()
    for i, item in enumerate(items):
        value = getattr(item, attr)
        if value in seen:
            raise ValueError(f"{where}[{i}].{attr}: expected a unique {attr}, got {value!r} again")
        seen.add(value)
    return seen


def check_activations(params: Any, *names: str) -> None:
    """Raise ValueError("<name>: ...") for the first named field outside [0, 1]."""
    for name in names:
        value = getattr(params, name)
        if not 0.0 <= value <= 1.0:
            raise ValueError(f"{name}: expected a number in [0, 1], got {value!r}")
