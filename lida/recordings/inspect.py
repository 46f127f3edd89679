"""What is in a recording, at a glance (`lida inspect FILE`).

Counts are recomputed from the message records themselves (tick = publish_time,
seq = sequence), not trusted from the metadata, so a file cut short by a crash is
summarised as well as a finished one; the metadata adds what only the recorder
knew (payloads it dropped or could not decode).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from mcap.records import Channel, Metadata, Schema
from mcap.records import Message as McapMessage

from recorder.stats import KeyStats
from recorder.writer import NS_PER_TICK

from .reader import PathLike, finished, records


def _scan(path: PathLike) -> tuple[dict[str, KeyStats], dict[str, dict[str, str]]]:
    """Per-topic stats and the metadata records, in one pass."""
    schema_names: dict[int, str] = {}
    topics: dict[int, str] = {}
    stats: dict[str, KeyStats] = {}
    meta: dict[str, dict[str, str]] = {}
    for record in records(path, tolerate_truncation=True):
        if isinstance(record, McapMessage):
            stats[topics[record.channel_id]].observe(record.sequence, record.publish_time // NS_PER_TICK)
        elif isinstance(record, Channel):
            topics[record.id] = record.topic
            stats.setdefault(record.topic, KeyStats(schema=schema_names.get(record.schema_id, "")))
        elif isinstance(record, Schema):
            schema_names[record.id] = record.name
        elif isinstance(record, Metadata):
            meta[record.name] = dict(record.metadata)
    return stats, meta


def _count(meta: dict[str, dict[str, str]], name: str) -> int:
    """A total from the recorder's lida.counts (0 when the file has none)."""
    try:
        return int(meta.get("lida.counts", {}).get(name, "0"))
    except ValueError:
        return 0


def summary(path: PathLike) -> dict[str, Any]:
    """Channels (topic, schema, count, first/last tick, gaps), totals, duration, completeness."""
    stats, meta = _scan(path)
    channels = [
        {
            "topic": topic,
            "schema": s.schema,
            "count": s.messages,
            "first_tick": s.first_tick,
            "last_tick": s.last_tick,
            "gaps": s.missing,
            "reordered": s.reordered,
        }
        for topic, s in sorted(stats.items())
    ]
    firsts = [s.first_tick for s in stats.values() if s.first_tick is not None]
    lasts = [s.last_tick for s in stats.values() if s.last_tick is not None]
    totals = {
        "messages": sum(s.messages for s in stats.values()),
        "channels": len(stats),
        "gaps": sum(s.missing for s in stats.values()),
        "reordered": sum(s.reordered for s in stats.values()),
        "restarts": sum(s.restarts for s in stats.values()),
        "unconfirmed": sum(s.unconfirmed for s in stats.values()),
        "undecodable": _count(meta, "undecodable"),
        "dropped": _count(meta, "dropped"),
    }
    is_finished = finished(path)
    lossless = totals["gaps"] == 0 and totals["undecodable"] == 0 and totals["dropped"] == 0
    return {
        "path": str(path),
        "size_bytes": Path(path).stat().st_size,
        "finished": is_finished,
        "complete": is_finished and lossless and meta.get("lida.gaps", {}).get("complete", "true") == "true",
        "channels": channels,
        "totals": totals,
        "first_tick": min(firsts) if firsts else None,
        "last_tick": max(lasts) if lasts else None,
        "duration_ticks": max(lasts) - min(firsts) if firsts else 0,
        "metadata": sorted(meta),
    }


def _tick(value: int | None) -> str:
    return "-" if value is None else str(value)


def _status(s: dict[str, Any]) -> str:
    if not s["finished"]:
        return "TRUNCATED (no footer: recorder killed?)"
    return "complete" if s["complete"] else "INCOMPLETE (messages lost)"


def format_channels(s: dict[str, Any]) -> str:
    """A compact text table: one header line, one row per channel, the totals."""
    totals = s["totals"]
    seconds = s["duration_ticks"] / 1000
    lines = [
        f"{s['path']}  {s['size_bytes'] / 1e6:.2f} MB  {_status(s)}",
        f"ticks {_tick(s['first_tick'])}..{_tick(s['last_tick'])} ({s['duration_ticks']} ticks = {seconds:.3f} s)",
    ]
    header = ("topic", "schema", "count", "first", "last", "gaps")
    rows = [
        (c["topic"], c["schema"] or "-", str(c["count"]), _tick(c["first_tick"]), _tick(c["last_tick"]), str(c["gaps"]))
        for c in s["channels"]
    ]
    rows.append(("total", "", str(totals["messages"]), "", "", str(totals["gaps"])))
    widths = [max(len(row[i]) for row in [header, *rows]) for i in range(len(header))]
    for row in [header, *rows]:
        left = [row[i].ljust(widths[i]) for i in range(2)]
        right = [row[i].rjust(widths[i]) for i in range(2, len(row))]
        lines.append("  ".join(left + right).rstrip())
    named = ("reordered", "restarts", "unconfirmed", "undecodable", "dropped")
    extras = [f"{name} {totals[name]}" for name in named if totals[name]]
    if extras:
        lines.append("also: " + ", ".join(extras))
    lines.append("metadata: " + (", ".join(s["metadata"]) or "none"))
    return "\n".join(lines)
