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


def type_name(kind: Any) -> str:
    """A field's type as a writer in another language reads it: int, float, str, bool, list[...], one of ..."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if kind is type(None):
        return "none"
    if origin is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(type_name(a) for a in args)
    if origin in (list, tuple):
        inner = [type_name(a) for a in args if a is not Ellipsis]
        return f"list[{', '.join(dict.fromkeys(inner)) or 'any'}]"
    if origin is dict:
        return f"table[{', '.join(type_name(a) for a in args)}]" if args else "table"
    if dataclasses.is_dataclass(kind):
        return "table"
    return getattr(kind, "__name__", str(kind))


def _shown(value: Any, kind: Any) -> str:
    """A default as the wire carries it: a float-typed field's integer default written as a float."""
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return _short(value)


def typed_rows(cls: type, prefix: str = "") -> list[tuple[str, str, str, str]]:
    """(key, type, default, meaning) for every field, nested dataclasses flattened with dots."""
    docs = field_docs(cls)
    hints = typing.get_type_hints(cls)
    out = []
    for f in dataclasses.fields(cls):
        key, kind = f"{prefix}{f.name}", hints.get(f.name)
        item, optional = _item_class(kind), _optional_class(kind)
        if dataclasses.is_dataclass(kind):
            out.append((key, "table", "(table)", docs.get(f.name, "")))
            out += typed_rows(kind, f"{key}.")
            continue
        out.append((key, type_name(kind), _shown(_default(f), kind), docs.get(f.name, "")))
        if optional is not None:
            out += typed_rows(optional, f"{key}.")
        elif item is not None:
            out += typed_rows(item, f"{key}[].")
    return out


MARKDOWN_BEGIN = "<!-- lida params --markdown: begin (generated; a test compares) -->"
MARKDOWN_END = "<!-- lida params --markdown: end -->"


def render_markdown() -> str:
    """Every module's parameters as Markdown tables: what PROTOCOL.md section 8 holds, between its markers."""
    lines = []
    for name, cls in module_params().items():
        lines += [f"### {name} (`{cls.__module__}.{cls.__name__}`)", "", "| key | type | default | meaning |",
                  "|---|---|---|---|"]
        for key, kind, default, meaning in typed_rows(cls):
            cells = [key, kind, default, meaning]
            lines.append("| " + " | ".join(c.replace("|", "\\|").replace("\n", " ") for c in cells) + " |")
        lines.append("")
    return "\n".join(lines).rstrip() + "\n"


def write_markdown(path: str) -> bool:
    """Put the tables between the markers of `path`; True if that changed the file."""
    with open(path) as file:
        text = file.read()
    start, end = text.index(MARKDOWN_BEGIN) + len(MARKDOWN_BEGIN), text.index(MARKDOWN_END)
    new = text[:start] + "\n\n" + render_markdown() + "\n" + text[end:]
    if new != text:
        with open(path, "w") as out:
            out.write(new)
    return new != text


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
