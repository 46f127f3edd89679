"""Sensory Motor Memory: the SMS's long-term memory, in a crash-safe SQLite store.

It holds the motor plan templates: the network files' text, by template name, with a
version that grows each time a template changes.

The store is SQLite in WAL mode with full synchronous commits: every write is one
transaction, so a process killed at any moment leaves the last committed state, and
another process may read it while it is written. ``":memory:"`` or an empty path keeps
the memory in the process only (the SMS core given no store directory).
"""

from __future__ import annotations

import sqlite3
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS templates (
    name TEXT PRIMARY KEY,
    text TEXT NOT NULL,
    source TEXT NOT NULL,
    version INTEGER NOT NULL
);
"""


class SensoryMotorMemory:
    """The templates in one SQLite file (WAL); every method commits before it returns."""

    def __init__(self, path: str | Path = ":memory:") -> None:
        target = str(path) if str(path) else ":memory:"
        if target != ":memory:":
            Path(target).parent.mkdir(parents=True, exist_ok=True)
        self.path = target
        self.db = sqlite3.connect(target, timeout=30.0, isolation_level=None, check_same_thread=False)
        if target != ":memory:":
            mode = self.db.execute("PRAGMA journal_mode=WAL").fetchone()[0]
            if str(mode).lower() != "wal":
                raise RuntimeError(f"{target}: SQLite would not use WAL mode (got {mode!r})")
        self.db.execute("PRAGMA synchronous=FULL")
        with self.db:
            self.db.executescript(_SCHEMA)

    # ----- templates -------------------------------------------------------------------
    def put_template(self, name: str, text: str, source: str) -> int:
        """Store a template's text; returns its version (unchanged text keeps the version)."""
        with self._transaction():
            row = self.db.execute("SELECT text, version FROM templates WHERE name = ?", (name,)).fetchone()
            if row is not None and row[0] == text:
                return int(row[1])
            version = 1 if row is None else int(row[1]) + 1
            self.db.execute(
                "INSERT OR REPLACE INTO templates (name, text, source, version) VALUES (?, ?, ?, ?)",
                (name, text, source, version),
            )
            return version

    def template(self, name: str) -> tuple[str, str, int] | None:
        """(text, source, version) of a stored template, or None."""
        row = self.db.execute("SELECT text, source, version FROM templates WHERE name = ?", (name,)).fetchone()
        return None if row is None else (row[0], row[1], int(row[2]))

    def templates(self) -> dict[str, tuple[str, str, int]]:
        """Every stored template: name -> (text, source, version), by name."""
        rows = self.db.execute("SELECT name, text, source, version FROM templates ORDER BY name").fetchall()
        return {r[0]: (r[1], r[2], int(r[3])) for r in rows}

    # ----- housekeeping ----------------------------------------------------------------
    def check(self) -> str:
        """SQLite's integrity check ("ok" when the file is sound)."""
        return str(self.db.execute("PRAGMA integrity_check").fetchone()[0])

    def close(self) -> None:
        """Close the connection (the data is already committed)."""
        self.db.close()

    def _transaction(self) -> _Transaction:
        return _Transaction(self.db)


class _Transaction:
    """BEGIN IMMEDIATE ... COMMIT (ROLLBACK on error): one atomic write."""

    def __init__(self, db: sqlite3.Connection) -> None:
        self.db = db

    def __enter__(self) -> sqlite3.Connection:
        self.db.execute("BEGIN IMMEDIATE")
        return self.db

    def __exit__(self, kind: Any, *_: Any) -> None:
        self.db.execute("ROLLBACK" if kind else "COMMIT")
