"""`lida top`: a live view of a running mind in the terminal, read only.

    lida top [--agent A1] [--refresh 0.25]      the live view (textual); q or Ctrl-C quits
    lida top --once [SECONDS]                   listen SECONDS (default 3), print one plain-text snapshot, exit

Per process: alive or not (its liveliness token `lida/<agent>/alive/<process>`), step rate (from
the steps of its health over wall time), last tick, tick lag, steps skipped, invalid and dropped
counts. Then the current conscious content (the last broadcast), the last selected behavior, the
SMS's running plan and the subsumption module whose command got out, and the world: the arm's
joints, hand and aperture and the object's height (from the simulator's ground truth).

It joins the mind's Zenoh network like a test's listener but declares **no** liveliness token (so
it never stands in the start-up barrier) and listens on no port: it connects to every port of the
default loopback mesh (LIDA_ZENOH_PORT) or opens ZENOH_CONFIG when set (another host: a config
whose connect endpoints reach the mind). It publishes nothing.

Three parts: `TopState` folds decoded messages and liveliness events into what is shown (no
Zenoh); `Feed` is the Zenoh session feeding it; `TopApp` is the textual application drawing it.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

from services.runtime.envelope import Message

# Schemas whose last message is shown (each found by schema, whichever module and channel carry it).
SHOWN = ("broadcast", "behavior", "motor_commands", "estimate", "ground_truth", "priming", "clock")
RATE_WINDOW_S = 5.0  # the step rate is taken over the healths of the last few seconds
STALE_S = 3.5  # a module with no health for this long shows no step rate (it stopped or went)


# --------------------------------------------------------------------------------------------
# The state: what is shown, folded from messages and liveliness events (no Zenoh here)


@dataclass
class ModuleRow:
    """One process of the mind as its health and its liveliness token tell it."""

    name: str
    alive: bool | None = None  # None: no token seen yet
    pacing: str = ""
    tick: int | None = None
    steps: int | None = None
    tick_lag: int | None = None
    skipped: int | None = None
    invalid: int | None = None
    dropped: int | None = None
    msgs_in: int | None = None
    msgs_out: int | None = None
    last_health: float | None = None  # monotonic s of the last health's arrival
    history: deque = field(default_factory=lambda: deque(maxlen=64))  # (arrival, steps)

    def rate(self, now: float) -> float | None:
        """Steps per wall second over the last healths; None before two of them, 0.0 once they stop coming."""
        if self.last_health is None:
            return None
        if now - self.last_health > STALE_S:
            return 0.0
        recent = [(t, s) for t, s in self.history if t >= self.last_health - RATE_WINDOW_S]
        if len(recent) < 2 or recent[-1][0] - recent[0][0] < 0.2:
            return None
        (t0, s0), (t1, s1) = recent[0], recent[-1]
        return max(0.0, (s1 - s0) / (t1 - t0))


def _int(value: Any) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) else None


def _num(value: Any) -> float | None:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _xyz(value: Any) -> list[float] | None:
    if isinstance(value, list) and value and all(_num(v) is not None for v in value):
        return [float(v) for v in value]
    return None


class TopState:
    """Everything `lida top` shows, folded from decoded messages and liveliness events.

    `fold(message, at)` takes one decoded message (its `key` set) and the monotonic time it
    arrived; `token(process, alive, at)` one liveliness event. Safe to call from Zenoh's threads
    while the view reads it: every method takes the lock.
    """

    def __init__(self, agent: str = "a1", processes: Iterable[str] = ()) -> None:
        self.agent = agent
        self.prefix = f"lida/{agent}/"
        self.rows: dict[str, ModuleRow] = {name: ModuleRow(name) for name in processes}
        self.last: dict[str, Message] = {}  # schema -> its last message
        self.plan_stopped: dict[str, bool] = {}  # plan -> its last estimate said it stopped
        self.messages = 0
        self.tokens = 0
        self.started = time.monotonic()
        self._lock = threading.RLock()

    def _row(self, name: str) -> ModuleRow:
        if name not in self.rows:
            self.rows[name] = ModuleRow(name)
        return self.rows[name]

    def token(self, process: str, alive: bool, at: float | None = None) -> None:
        """A liveliness token of `process` appeared (alive) or went away."""
        with self._lock:
            self.tokens += 1
            self._row(process).alive = alive

    def token_key(self, key: str, alive: bool, at: float | None = None) -> None:
        """A liveliness event by its key, lida/<agent>/alive/<process> (other keys are ignored)."""
        head = self.prefix + "alive/"
        if key.startswith(head) and "/" not in key[len(head) :]:
            self.token(key[len(head) :], alive, at)

    def fold(self, message: Message, at: float | None = None) -> None:
        """Take one decoded message into the view; a body of an unexpected shape is ignored, never raised."""
        at = time.monotonic() if at is None else at
        parts = message.key.split("/")
        channel = parts[3] if len(parts) == 4 else ""
        with self._lock:
            self.messages += 1
            if message.schema == "health" or channel == "health":
                self._health(parts[2] if len(parts) == 4 else message.src, message.body, at)
                return
            if message.schema not in SHOWN:
                return
            self.last[message.schema] = message
            if message.schema == "estimate":
                plan = message.body.get("plan")
                if isinstance(plan, str):
                    self.plan_stopped[plan] = message.body.get("stopped") is True
            elif message.schema == "motor_commands":
                plan = message.body.get("plan")
                if isinstance(plan, str) and message.body.get("commands"):
                    self.plan_stopped.setdefault(plan, False)

    def _health(self, module: str, body: dict, at: float) -> None:
        row = self._row(module)
        pacing = body.get("pacing")
        row.pacing = pacing if isinstance(pacing, str) else row.pacing
        for name in ("tick", "steps", "tick_lag", "skipped", "invalid", "dropped", "msgs_in", "msgs_out"):
            value = _int(body.get(name))
            if value is not None:
                setattr(row, name, value)
        if row.steps is not None:
            if row.history and row.steps < row.history[-1][1]:  # the process started again
                row.history.clear()
            row.history.append((at, row.steps))
        row.last_health = at

    # ---- what is shown, as plain values

    def snapshot_rows(self, now: float | None = None) -> list[dict[str, Any]]:
        """One dict per process, in the mind's order then by name: what the modules table shows."""
        now = time.monotonic() if now is None else now
        with self._lock:
            return [
                {
                    "name": r.name,
                    "alive": r.alive,
                    "pacing": r.pacing,
                    "tick": r.tick,
                    "rate": r.rate(now),
                    "lag": r.tick_lag,
                    "skipped": r.skipped,
                    "invalid": r.invalid,
                    "dropped": r.dropped,
                    "health_age": None if r.last_health is None else max(0.0, now - r.last_health),
                }
                for r in self.rows.values()
            ]

    def newest_tick(self) -> int | None:
        """The newest simulated tick heard: the clock, the truth or any health."""
        with self._lock:
            ticks = [m.tick for s, m in self.last.items() if s in ("clock", "ground_truth")]
            ticks += [r.tick for r in self.rows.values() if r.tick is not None]
            return max(ticks) if ticks else None

    def conscious(self) -> str:
        """The current conscious content: the last broadcast's coalition."""
        with self._lock:
            m = self.last.get("broadcast")
        if m is None:
            return "none since lida top joined"
        coalition = m.body.get("coalition") if isinstance(m.body.get("coalition"), dict) else {}
        nodes = []
        for node in coalition.get("nodes") or []:
            if not isinstance(node, dict):
                continue
            act = _num(node.get("activation"))
            extra = {k: v for k, v in node.items() if k not in ("id", "activation", "built_by") and _scalar(v)}
            text = f"{node.get('id')}" + (f" {act:.2f}" if act is not None else "")
            if extra:
                text += " {" + ", ".join(f"{k}: {_fmt(v)}" for k, v in extra.items()) + "}"
            nodes.append(text)
        number = _int(m.body.get("number"))
        act = _num(coalition.get("activation"))
        head = f"#{number} " if number is not None else ""
        head += f"({m.body.get('trigger')}) at tick {m.tick}: {coalition.get('codelet')}"
        head += f" {act:.2f}" if act is not None else ""
        return head + (": " + "; ".join(nodes) if nodes else "")

    def behavior(self) -> str:
        """The last selected behavior."""
        with self._lock:
            m = self.last.get("behavior")
        if m is None:
            return "none since lida top joined"
        b = m.body
        act = _num(b.get("activation"))
        text = f"{b.get('action')} (scheme {b.get('scheme')}, {b.get('id')}) at tick {m.tick}"
        text += f", activation {act:.2f}" if act is not None else ""
        bindings = b.get("bindings") if isinstance(b.get("bindings"), dict) else {}
        if bindings:
            text += ", bindings " + " ".join(f"{k}={_fmt(v)}" for k, v in bindings.items())
        return text

    def sms(self) -> str:
        """The SMS's running plan and the module whose command got out (from its motor commands and estimates)."""
        with self._lock:
            motor, estimate = self.last.get("motor_commands"), self.last.get("estimate")
            priming = self.last.get("priming")
            stopped = dict(self.plan_stopped)
        if motor is None and estimate is None and priming is None:
            return "no plan since lida top joined"
        parts = []
        if motor is not None:
            plan = motor.body.get("plan")
            state = " (stopped)" if stopped.get(plan) else ""
            text = f"plan {plan}{state}, module {motor.body.get('module')}"
            lines = motor.body.get("modules") if isinstance(motor.body.get("modules"), dict) else {}
            if lines:
                text += " (" + ", ".join(f"{line}: {mod}" for line, mod in lines.items()) + ")"
            parts.append(text + f" at tick {motor.tick}")
        if estimate is not None:
            e = estimate.body
            text = f"estimate of {e.get('plan')}: {e.get('estimation')}, moves {e.get('moves')}"
            text += ", stopped" if e.get("stopped") is True else ""
            parts.append(text)
        if priming is not None and isinstance(priming.body.get("plans"), list):
            plans = [p for p in priming.body["plans"] if isinstance(p, dict)]
            if plans:
                parts.append("priming " + ", ".join(
                    f"{p.get('plan')} {p.get('state')} tension {_fmt(p.get('tension'))}" for p in plans))
        return "; ".join(parts)

    def world(self) -> list[str]:
        """The arm's pose and the object (or the push world's robot, or the finger), from the ground truth."""
        with self._lock:
            m = self.last.get("ground_truth")
        if m is None:
            return ["no ground truth since lida top joined"]
        t = m.body
        lines = []
        joints = t.get("joints") if isinstance(t.get("joints"), dict) else {}
        if joints:
            lines.append("joints " + "  ".join(f"{k} {_fmt(v, 3)}" for k, v in joints.items()) + " rad")
        hand = _xyz(t.get("hand"))
        if hand:
            text = "hand (" + ", ".join(f"{v:.3f}" for v in hand) + ") m"
            aperture = _num(t.get("aperture"))
            lines.append(text + (f", aperture {aperture:.3f} m" if aperture is not None else ""))
        obj = _xyz(t.get("object"))
        if obj and len(obj) == 3:
            text = f"object height {obj[2]:.3f} m"
            rise = _num(t.get("object_rise"))
            text += f" (rise {rise:+.3f})" if rise is not None else ""
            flags = [name for name in ("object_held", "object_lifted") if name in t]
            text += "".join(f", {name.removeprefix('object_')} {'yes' if t[name] else 'no'}" for name in flags)
            lines.append(text)
        elif "object" in t:
            lines.append("object: none")
        robot = _xyz(t.get("robot"))
        if robot:
            lines.append(f"robot x {robot[0]:.3f} y {robot[1]:.3f} m, yaw {robot[2]:.3f} rad")
        finger = _xyz(t.get("finger"))
        if finger:
            lines.append(f"finger ({finger[0]:.3f}, {finger[1]:.3f}) m, phase {t.get('phase')}")
        if _int(t.get("trial")) is not None:
            lines.append(f"trial {t['trial']}")
        return [f"tick {m.tick}: " + (lines[0] if lines else "(nothing known)"), *lines[1:]]


def _scalar(value: Any) -> bool:
    return isinstance(value, (str, int, float, bool))


def _fmt(value: Any, digits: int = 3) -> str:
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


# --------------------------------------------------------------------------------------------
# Plain text (--once) and the table's cells


COLUMNS = ("process", "alive", "pacing", "tick", "steps/s", "lag", "skipped", "invalid", "dropped", "health")


def _alive_text(alive: bool | None) -> str:
    return {True: "yes", False: "GONE", None: "-"}[alive]


def row_cells(row: dict[str, Any]) -> tuple[str, ...]:
    """The table's cells of one process (the same in the live view and the snapshot)."""

    def number(value: Any) -> str:
        return "-" if value is None else str(value)

    rate = row["rate"]
    age = row["health_age"]
    return (
        row["name"],
        _alive_text(row["alive"]),
        row["pacing"] or "-",
        number(row["tick"]),
        "-" if rate is None else f"{rate:.1f}",
        number(row["lag"]),
        number(row["skipped"]),
        number(row["invalid"]),
        number(row["dropped"]),
        "-" if age is None else f"{age:.1f} s ago",
    )


def cognition_lines(state: TopState) -> list[tuple[str, str]]:
    return [("conscious", state.conscious()), ("behavior", state.behavior()), ("sms", state.sms())]


def title(state: TopState) -> str:
    tick = state.newest_tick()
    return f"lida top: agent {state.agent}, tick {'-' if tick is None else tick}"


def render_text(state: TopState, now: float | None = None) -> str:
    """One plain-text snapshot of everything shown."""
    rows = [COLUMNS, *(row_cells(r) for r in state.snapshot_rows(now))]
    widths = [max(len(r[i]) for r in rows) for i in range(len(COLUMNS))]
    table = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip() for r in rows]
    out = [title(state), "", *table, ""]
    out += [f"{name:<10} {text}" for name, text in cognition_lines(state)]
    world = state.world()
    out += [f"{'world':<10} {world[0]}", *(f"{'':<10} {line}" for line in world[1:])]
    return "\n".join(out)


# --------------------------------------------------------------------------------------------
# The Zenoh session feeding the state


class Feed:
    """A read-only session on a mind: data and health into `state`, liveliness tokens (with history).

    It connects to every port of the mesh and listens on none (a process not in the mesh's list
    gets no listening endpoint, zenoh_session.config), or opens ZENOH_CONFIG; it declares no
    token and no publisher.
    """

    def __init__(self, settings, processes: list[str], state: TopState, keys: list[str]) -> None:  # noqa: ANN001
        import zenoh

        from services.runtime.envelope import decode
        from services.runtime.step import Expander
        from services.runtime.zenoh_session import open_watcher

        self._decode = decode
        self._expander = Expander(settings.prefix)  # step messages are folded as the channels they carry
        self.state = state
        self.session = open_watcher(settings, "lida-top", processes)
        self._alive = zenoh.SampleKind.PUT
        self._subs = [self.session.declare_subscriber(key, self._on_sample) for key in keys]
        self._liveliness = self.session.liveliness().declare_subscriber(
            f"{settings.prefix}/alive/*", self._on_token, history=True
        )

    def _on_sample(self, sample) -> None:  # noqa: ANN001 - zenoh.Sample
        at = time.monotonic()
        key = str(sample.key_expr)
        with contextlib.suppress(Exception):  # a message that does not decode is not shown
            for message in self._expander.view(self._decode(sample.payload.to_bytes(), key)):
                self.state.fold(message, at)

    def _on_token(self, sample) -> None:  # noqa: ANN001 - zenoh.Sample
        self.state.token_key(str(sample.key_expr), sample.kind == self._alive, time.monotonic())

    def close(self) -> None:
        for entity in [self._liveliness, *self._subs]:
            with contextlib.suppress(Exception):
                entity.undeclare()
        with contextlib.suppress(Exception):
            self.session.close()


def subscriptions(prefix: str, mind) -> list[str]:  # noqa: ANN001 - wiring.Wiring
    """The keys `lida top` listens to: every health, and the step messages of the modules that publish a
    schema it shows (not the rest of lida/<agent>/**: the sensory memory's features it would only throw away)."""
    keys = [f"{prefix}/*/health", f"{prefix}/{mind.clock}/clock"]
    for module in mind.modules.values():
        if any(schema in SHOWN for schema in module.publishes.values()):
            keys.append(f"{prefix}/{module.name}/step")
    return keys


# --------------------------------------------------------------------------------------------
# The textual application


def make_app(state: TopState, refresh: float = 0.25, clock: Callable[[], float] = time.monotonic):  # noqa: ANN201
    """The textual App drawing `state` every `refresh` seconds (imported here: --once needs no textual)."""
    from rich.text import Text
    from textual.app import App, ComposeResult
    from textual.binding import Binding
    from textual.containers import Vertical
    from textual.widgets import DataTable, Footer, Header, Static

    class TopApp(App):
        """Modules table, cognition panel, world panel; q or Ctrl-C quits."""

        TITLE = "lida top"
        CSS = """
        #modules { height: auto; max-height: 14; }
        .panel { border: round $accent; padding: 0 1; height: auto; }
        """
        BINDINGS = [
            Binding("q", "quit", "Quit"),
            Binding("ctrl+c", "quit", "Quit", show=False, priority=True),
        ]

        def __init__(self) -> None:
            super().__init__()
            self.state = state
            self.clock = clock

        def compose(self) -> ComposeResult:
            yield Header()
            with Vertical():
                yield DataTable(id="modules", cursor_type="row", zebra_stripes=True)
                yield Static(id="cognition", classes="panel")
                yield Static(id="world", classes="panel")
            yield Footer()

        def on_mount(self) -> None:
            table = self.query_one("#modules", DataTable)
            for column in COLUMNS:
                table.add_column(column, key=column)
            self.query_one("#cognition", Static).border_title = "cognition"
            self.query_one("#world", Static).border_title = "world (ground truth)"
            self.update_view()
            self.set_interval(refresh, self.update_view)

        def update_view(self) -> None:
            self.sub_title = title(self.state).removeprefix("lida top: ")
            table = self.query_one("#modules", DataTable)
            for row in self.state.snapshot_rows(self.clock()):
                cells = row_cells(row)
                styled = [Text(c) for c in cells]
                styled[1].stylize({"yes": "bold green", "GONE": "bold red"}.get(cells[1], "dim"))
                if row["name"] not in table.rows:
                    table.add_row(*styled, key=row["name"])
                else:
                    for column, cell in zip(COLUMNS, styled, strict=True):
                        table.update_cell(row["name"], column, cell)
            cognition = Text()
            for i, (name, text) in enumerate(cognition_lines(self.state)):
                cognition.append(("\n" if i else "") + f"{name:<10}", style="bold")
                cognition.append(text)
            self.query_one("#cognition", Static).update(cognition)
            self.query_one("#world", Static).update(Text("\n".join(self.state.world())))

    return TopApp()


# --------------------------------------------------------------------------------------------
# The command


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="lida top",
        description="A live view of a running mind (read only): per process alive, step rate, tick lag, invalid "
        "and dropped; the conscious content, the last behavior, the SMS's plan, the arm and the object. It joins "
        "the mind's Zenoh network (LIDA_ZENOH_PORT's loopback mesh, or ZENOH_CONFIG) without a token or a port.",
    )
    p.add_argument("--agent", default=None, help="the mind's LIDA_AGENT (default: LIDA_AGENT, else a1)")
    p.add_argument("--refresh", type=_seconds, default=0.25, help="seconds between redraws (default 0.25)")
    p.add_argument(
        "--once",
        type=_seconds,
        nargs="?",
        const=3.0,
        default=None,
        metavar="SECONDS",
        help="listen SECONDS (default 3), print one plain-text snapshot and exit (no terminal needed); "
        "exit 1 if no process of the mind was heard",
    )
    return p


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (0 < value < 1e6):
        raise argparse.ArgumentTypeError(f"expected a number of seconds above 0, got {text!r}")
    return value


def main(argv: list[str] | None = None) -> int:
    from services.runtime.settings import SettingsError, from_env
    from services.runtime.wiring import WiringError, wiring

    args = parser().parse_args(sys.argv[1:] if argv is None else argv)
    env = dict(os.environ)
    if args.agent is not None:
        env["LIDA_AGENT"] = args.agent
    try:
        settings = from_env(env)
        mind = wiring(settings.mind_path())
    except (SettingsError, WiringError, OSError) as exc:
        print(f"lida top: {exc}", file=sys.stderr)
        return 2
    state = TopState(settings.agent, mind.processes)
    try:
        feed = Feed(settings, mind.processes, state, subscriptions(settings.prefix, mind))
    except Exception as exc:  # zenoh.ZError: a bad ZENOH_CONFIG, an endpoint it cannot use
        print(f"lida top: cannot open a Zenoh session: {exc}", file=sys.stderr)
        return 2
    try:
        if args.once is not None:
            try:
                time.sleep(args.once)
            except KeyboardInterrupt:
                return 130
            print(render_text(state))
            if not any(r["alive"] or r["health_age"] is not None for r in state.snapshot_rows()):
                where = settings.zenoh_config or f"the loopback mesh from LIDA_ZENOH_PORT={settings.zenoh_port}"
                print(f"lida top: heard no process of {settings.prefix} in {args.once:g} s on {where}",
                      file=sys.stderr)
                return 1
            return 0
        make_app(state, args.refresh).run()
        return 0
    finally:
        feed.close()


if __name__ == "__main__":
    sys.exit(main())
