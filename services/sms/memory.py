"""Sensory Motor Memory: the SMS's long-term memory, in a crash-safe SQLite store.

It holds the motor plan templates (the network files' text, by template name, with a
version that grows each time a template changes) and the memory of errors of chapter 5
(n errors, s switches of their sign and the current error type, by template: lines 1196-1199).
For chapter 6's sensorimotor learning it holds the rewards databases (Q(x, m) by template,
learning FSM, state and command) and each FSM's memory of reward errors, kept in the same
``errors`` table under the name ``"<template>/<fsm>"``: they persist across plans (the trials
of a condition) and across restarts.

The store is SQLite in WAL mode with full synchronous commits: every write is one
transaction, so a process killed at any moment leaves the last committed state, and
another process may read it while it is written. ``":memory:"`` or an empty path keeps
the memory in the process only (the SMS core given no store directory).
"""

from __future__ import annotations

import math
import sqlite3
from dataclasses import dataclass
from pathlib import Path
from typing import Any

_SCHEMA = """
CREATE TABLE IF NOT EXISTS templates (
    name TEXT PRIMARY KEY,
    text TEXT NOT NULL,
    source TEXT NOT NULL,
    version INTEGER NOT NULL
);
CREATE TABLE IF NOT EXISTS errors (
    name TEXT PRIMARY KEY,
    n INTEGER NOT NULL,
    s INTEGER NOT NULL,
    type INTEGER NOT NULL
);
CREATE TABLE IF NOT EXISTS rewards (
    template TEXT NOT NULL,
    fsm TEXT NOT NULL,
    state TEXT NOT NULL,
    command TEXT NOT NULL,
    q REAL NOT NULL,
    PRIMARY KEY (template, fsm, state, command)
);
"""


def errors_name(template: str, fsm: str) -> str:
    """The name a learning FSM's memory of reward errors is kept under in the ``errors`` table."""
    return f"{template}/{fsm}"


@dataclass(frozen=True)
class ErrorMemory:
    """The memory of errors (ch. 5): n errors, s sign switches, the type (+1, -1; 0 before any)."""

    n: int = 0
    s: int = 0
    type: int = 0

    def after(self, error: float) -> ErrorMemory:
        """The memory once `error` (estimated minus actual) is remembered; an error of 0 has no type.

        "If the two errors have different types, one instance of error-switching will be
        accumulated to variable s; otherwise the value of s does not change" (line 1197).
        """
        if not math.isfinite(error) or error == 0.0:
            return self
        kind = 1 if error > 0 else -1
        switched = self.type != 0 and kind != self.type
        return ErrorMemory(self.n + 1, self.s + int(switched), kind)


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

    # ----- the memory of errors ------------------------------------------------------------
    def errors(self, name: str) -> ErrorMemory:
        """The memory of errors kept for template `name` (empty if none yet)."""
        row = self.db.execute("SELECT n, s, type FROM errors WHERE name = ?", (name,)).fetchone()
        return ErrorMemory() if row is None else ErrorMemory(int(row[0]), int(row[1]), int(row[2]))

    def remember_error(self, name: str, error: float) -> ErrorMemory:
        """Update template `name`'s memory of errors with one trial's error; returns the new memory."""
        with self._transaction():
            row = self.db.execute("SELECT n, s, type FROM errors WHERE name = ?", (name,)).fetchone()
            before = ErrorMemory() if row is None else ErrorMemory(int(row[0]), int(row[1]), int(row[2]))
            after = before.after(error)
            self.db.execute(
                "INSERT OR REPLACE INTO errors (name, n, s, type) VALUES (?, ?, ?, ?)",
                (name, after.n, after.s, after.type),
            )
            return after

    def forget_errors(self, name: str) -> None:
        """Empty template `name`'s memory of errors (a new sequence of trials)."""
        with self._transaction():
            self.db.execute("DELETE FROM errors WHERE name = ?", (name,))

    # ----- the rewards databases (ch. 6) ----------------------------------------------------
    def rewards(self, template: str, fsm: str) -> dict[tuple[str, str], float]:
        """A learning FSM's rewards: (state, command) -> Q (the pairs never updated are absent)."""
        rows = self.db.execute(
            "SELECT state, command, q FROM rewards WHERE template = ? AND fsm = ? ORDER BY state, command",
            (template, fsm),
        ).fetchall()
        return {(r[0], r[1]): float(r[2]) for r in rows}

    def learn(self, template: str, fsm: str, state: str, command: str, q: float, error: float) -> ErrorMemory:
        """One reward update, atomically: Q(state, command) = `q`, and `error` into the FSM's memory of errors."""
        name = errors_name(template, fsm)
        with self._transaction():
            self.db.execute(
                "INSERT OR REPLACE INTO rewards (template, fsm, state, command, q) VALUES (?, ?, ?, ?, ?)",
                (template, fsm, state, command, float(q)),
            )
            row = self.db.execute("SELECT n, s, type FROM errors WHERE name = ?", (name,)).fetchone()
            before = ErrorMemory() if row is None else ErrorMemory(int(row[0]), int(row[1]), int(row[2]))
            after = before.after(error)
            if after != before:
                self.db.execute(
                    "INSERT OR REPLACE INTO errors (name, n, s, type) VALUES (?, ?, ?, ?)",
                    (name, after.n, after.s, after.type),
                )
            return after

    def forget_rewards(self, template: str, fsm: str | None = None) -> None:
        """Empty a template's rewards and memories of reward errors (one FSM's, or all its FSMs')."""
        with self._transaction():
            if fsm is None:
                self.db.execute("DELETE FROM rewards WHERE template = ?", (template,))
                self.db.execute("DELETE FROM errors WHERE name LIKE ? ESCAPE '\\'", (_like(template) + "/%",))
            else:
                self.db.execute("DELETE FROM rewards WHERE template = ? AND fsm = ?", (template, fsm))
                self.db.execute("DELETE FROM errors WHERE name = ?", (errors_name(template, fsm),))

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


def _like(text: str) -> str:
    """`text` as a literal LIKE pattern (escape character a backslash)."""
    return text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")
