"""`lida params`: every module's parameters with their defaults and what they mean.

The documentation is read from the parameter dataclasses themselves (the comment after
each field), so it cannot drift from the code; a test checks every field has one.
"""

from __future__ import annotations

import dataclasses
import inspect
import re
import types
import typing
from typing import Any

from services.runtime.wiring import wiring

_FIELD = re.compile(r"^\s+(\w+)\s*:\s*[^#]*?(?:#\s*(.*))?$")


def field_docs(cls: type) -> dict[str, str]:
    """Field name -> its trailing comment, for a dataclass and its bases."""
    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if not dataclasses.is_dataclass(klass) or klass is object:
            continue
        try:
            lines = inspect.getsource(klass).splitlines()
        except (OSError, TypeError):
            continue
        pending: list[str] = []
        for line in lines:
            stripped = line.strip()
            if stripped.startswith("#"):
                pending.append(stripped.lstrip("# "))
                continue
            match = _FIELD.match(line)
            if match and match.group(1) in {f.name for f in dataclasses.fields(klass)}:
                comment = match.group(2) or " ".join(pending)
                if comment:
                    docs[match.group(1)] = comment.strip()
            pending = []
    return docs


def _item_class(kind: Any) -> type | None:
    """The dataclass of a list's items, if it is a list of dataclasses."""
    if typing.get_origin(kind) is list:
        (arg,) = typing.get_args(kind) or (None,)
        if dataclasses.is_dataclass(arg):
            return arg
    return None


def _optional_class(kind: Any) -> type | None:
    """The dataclass of an optional table (``X | None``), if it is one."""
    args = typing.get_args(kind) if typing.get_origin(kind) in (typing.Union, types.UnionType) else ()
    tables = [a for a in args if dataclasses.is_dataclass(a)]
    return tables[0] if len(tables) == 1 and type(None) in args else None


def _default(f: dataclasses.Field) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return "(required)"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def rows(cls: type, prefix: str = "") -> list[tuple[str, str, str]]:
    """(key, default, meaning) for every field, nested dataclasses flattened with dots."""
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        key = f"{prefix}{f.name}"
        kind = hints.get(f.name)
        item = _item_class(kind)
        optional = _optional_class(kind)
        if dataclasses.is_dataclass(kind):
            out.append((key, "(table)", docs.get(f.name, "")))
            out += rows(kind, f"{key}.")
        elif optional is not None:  # an optional table: none unless declared
            out.append((key, _short(_default(f)), docs.get(f.name, "")))
            out += rows(optional, f"{key}.")
        elif item is not None:
            out.append((key, _short(_default(f)), docs.get(f.name, "")))
            out += rows(item, f"{key}[].")
        else:
            out.append((key, _short(_default(f)), docs.get(f.name, "")))
    return out


def module_params() -> dict[str, type]:
    """Each module of the mind and its parameter dataclass."""
    return {m.name: m.core_class().Params for m in wiring().modules.values() if m.core}


def render(module: str | None = None) -> str:
    """The parameter reference as text."""
    lines = []
    for name, cls in module_params().items():
        if module and name != module:
            continue
        lines.append(f"[{name}]  ({cls.__module__}.{cls.__name__})")
        for key, default, meaning in rows(cls):
            lines.append(f"  {key:32s} = {default:30s} {meaning}")
        lines.append("")
    return "\n".join(lines)
