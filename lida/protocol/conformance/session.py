"""One candidate run: start the program, open the barrier, feed it bad input, play, stop it.

Lockstep play is gated by the candidate's own promises: a recorded input is released once the
candidate's watermark has come within `LEAD` ticks of it, so a candidate that steps before its
inputs are complete, or stops promising, shows it (by wrong outputs, or by a stall) instead of
being carried along by inputs that all arrived at once. Realtime play paces the recorded inputs
to the wall clock: by the harness's own clock messages, or by the candidate's when it is the clock.
"""

from __future__ import annotations

import contextlib
import math
import os
import signal
import subprocess
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import msgpack

from lida.launch import mind_env
from services.runtime.envelope import Message, encode
from services.runtime.pacing import CLOCK_EVERY
from services.runtime.paths import ROOT
from services.runtime.settings import Settings

from .plan import Event, Plan
from .secure import SecureRouter
from .wire import Wire

LEAD = 100  # ticks of recorded input released ahead of the candidate's promise
START_TIMEOUT_S = 60.0
BARRIER_GRACE_S = 1.5  # after its token, watch this long for a candidate that does not wait (health: 1 s)
STALL_S = 15.0
HEALTH_WAIT_S = 3.5
EXIT_TIMEOUT_S = 10.0
FAR_TICK = 2**40  # a forged stamp, far past any receiver's time plus HORIZON (PROTOCOL.md rules 6 and 8)
FAR_SEQ = 10**9  # a forged seq jump, far past SEQ_JUMP


@dataclass
class Run:
    """What one candidate run did, for the checks."""

    pacing: str
    ticks: int
    sent: int = 0  # messages published on keys the candidate subscribes to
    invalid_sent: list[str] = field(default_factory=list)  # the kinds of bad input it was fed
    hostile_sent: list[str] = field(default_factory=list)  # the kinds (section 2.3) of the hostile ones
    clock_tick: int = -1  # the last clock tick the harness published (realtime, the candidate not the clock)
    inputs: list[Message] = field(default_factory=list)  # the data messages it was fed
    barrier_at: float = 0.0
    token_after_s: float = -1.0
    played_at: float = 0.0
    ended_at: float = 0.0
    signalled_at: float = 0.0
    exited_before_signal: bool = False
    exit_code: int | None = None
    stall: str = ""
    log: Path = Path()
    last_words: str = ""  # the end of its output, when it exited unasked


class CandidateFailed(RuntimeError):
    """The candidate did not start or could not be driven (the message says what it did)."""


def _env(plan: Plan, pacing: str, ticks: int, port_base: int, folder: Path) -> dict[str, str]:
    settings = Settings(
        agent=plan.run["agent"],
        scenario=plan.scenario,
        pacing=pacing,
        seed=int(plan.run["seed"]),
        ticks=ticks,
        zenoh_port=port_base,
        store=str(folder / "store"),
        recording=str(folder / "unused.mcap"),
    )
    return mind_env(settings, PYTHONUNBUFFERED="1")


def invalid_inputs(plan: Plan) -> list[tuple[str, str, bytes]]:
    """(kind, key, payload): one of each kind of bad input, on the candidate's first consumed key."""
    first = next((e for e in plan.lockstep_steps() if e.carried), None)
    if first is None:
        return []
    key, good = first.key, first.message
    wire = good.to_wire()
    bad = [
        ("not msgpack", key, b"\xc1\xff\x00"),
        ("not a map", key, msgpack.packb([1, 2, 3])),
        ("unknown envelope field", key, msgpack.packb({**wire, "extra": 1}, use_bin_type=True)),
        ("missing envelope field", key, msgpack.packb({k: v for k, v in wire.items() if k != "seq"})),
        ("other version", key, msgpack.packb({**wire, "version": good.version + 1}, use_bin_type=True)),
        ("body against its schema", key, msgpack.packb({**wire, "body": {"nonsense": True}}, use_bin_type=True)),
        ("non-string map key", key, msgpack.packb({**wire, "body": {1: 2}}, use_bin_type=True)),
    ]
    nan = _with_nan(good.body)
    if nan is not None:
        bad.append(("NaN in the body", key, msgpack.packb({**wire, "body": nan}, use_bin_type=True)))
    return bad


def hostile_key(plan: Plan) -> str | None:
    """The key the hostile inputs go to: the step key of the producer whose data comes first (as for the bad inputs)."""
    first = next((e for e in plan.lockstep_steps() if e.carried), None)
    return first.key if first is not None else None


def hostile_inputs(plan: Plan, last: Message) -> list[tuple[str, bytes]]:
    """(kind, payload): schema-valid messages on `last`'s key that rules 5-7 must drop, `last` being the
    latest real message released there: its copy (a repeated seq), another module's src, a forged far
    tick with a forged seq jump (the tick rule comes first; a dropped message moves no seq)."""
    owner = last.src
    other = next(m for m in [*plan.mind.names, "recorder"] if m not in (owner, plan.module))
    return [
        ("seq", encode(last)),
        ("src", encode(replace(last, src=other))),
        ("tick", encode(replace(last, seq=last.seq + 1 + FAR_SEQ, tick=FAR_TICK))),
    ]


def _with_nan(body: object) -> object | None:
    """The body with its first float made NaN (None if it has no float)."""
    if isinstance(body, float):
        return math.nan
    if isinstance(body, dict):
        for k, v in body.items():
            changed = _with_nan(v)
            if changed is not None:
                return {**body, k: changed}
    if isinstance(body, list):
        for i, v in enumerate(body):
            changed = _with_nan(v)
            if changed is not None:
                return [*body[:i], changed, *body[i + 1 :]]
    return None


class Session:
    """Drives one candidate run over real Zenoh."""

    def __init__(self, plan: Plan, command: list[str], pacing: str, ticks: int, port_base: int, folder: Path,
                 router: SecureRouter | None = None) -> None:
        self.plan, self.command, self.folder = plan, command, folder
        folder.mkdir(parents=True, exist_ok=True)
        self.run = Run(pacing, ticks, log=folder / "candidate.log")
        self.env = _env(plan, pacing, ticks, port_base, folder)
        if router is not None:  # the secure profile: the candidate a client of the router, with its own certificate
            self.env["ZENOH_CONFIG"] = str(router.candidate_config)
        self.wire = Wire(plan, port_base, router.harness_config() if router is not None else None)
        self.proc: subprocess.Popen | None = None
        self.hostile_key = hostile_key(plan)
        self._hostile_done = False

    # ----- the whole run ------------------------------------------------------------
    def execute(self) -> Run:
        """Start, barrier, bad input, play, end; the Run says what happened."""
        try:
            self._start()
            self._barrier()
            self._feed_invalid()
            if self.run.pacing == "lockstep":
                self._play_lockstep()
            else:
                self._play_realtime()
            self._end()
        finally:
            self._kill()
            self.wire.close()
        return self.run

    def _start(self) -> None:
        log = open(self.run.log, "wb")  # noqa: SIM115 - closed with the process
        started = time.monotonic()
        try:
            self.proc = subprocess.Popen(
                self.command, env=self.env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
            )
        except OSError as exc:
            raise CandidateFailed(f"cannot start {self.command[0]!r}: {exc}") from None
        module = self.plan.module
        while module not in self.wire.alive.put:
            if self.proc.poll() is not None:
                raise CandidateFailed(f"it exited with code {self.proc.returncode} before declaring "
                                      f"{self.plan.prefix}/alive/{module}\n{self.log_tail()}")
            if time.monotonic() - started > START_TIMEOUT_S:
                raise CandidateFailed(f"no liveliness token {self.plan.prefix}/alive/{module} within "
                                      f"{START_TIMEOUT_S:.0f} s\n{self.log_tail()}")
            self.wire.wait(0.05)
        self.run.token_after_s = self.wire.alive.put[module] - started

    def _barrier(self) -> None:
        end = time.monotonic() + BARRIER_GRACE_S
        while time.monotonic() < end:
            self.wire.wait(end - time.monotonic())
        self.run.barrier_at = time.monotonic()
        self.wire.open_barrier()

    def _feed_invalid(self) -> None:
        for kind, key, payload in invalid_inputs(self.plan):
            self.wire.put(key, payload)
            self.run.sent += 1
            self.run.invalid_sent.append(kind)

    def _release(self, event: Event) -> None:
        self.wire.put(event.key, event.payload)
        self.run.sent += 1
        self.run.inputs += event.carried
        if event.carried and event.key == self.hostile_key and not self._hostile_done:
            self._feed_hostile(event.key, event.message)

    def _feed_hostile(self, key: str, last: Message) -> None:
        """Right after the first real message on the hostile key: messages the trust rules must drop."""
        if self.run.pacing == "realtime" and not self.plan.is_clock and self.run.clock_tick < 0:
            return  # not before the candidate has a clock to judge them by (the next message will do)
        self._hostile_done = True
        for kind, payload in hostile_inputs(self.plan, last):
            self.wire.put(key, payload)
            self.run.sent += 1
            self.run.hostile_sent.append(kind)
        if self.run.pacing == "realtime" and not self.plan.is_clock:
            # a clock stamped far ahead (rule 8), with the seq the next real one will have
            self.wire.forge(self.plan.mind.clock, "clock", FAR_TICK, {"rate": 1.0, "every": CLOCK_EVERY})
            self.run.sent += 1
            self.run.hostile_sent.append("clock")

    # ----- lockstep -------------------------------------------------------------------
    def _play_lockstep(self) -> None:
        self.run.played_at = time.monotonic()
        pending = sorted(self.plan.lockstep_steps(), key=lambda e: e.gate)
        index, last_change, seen = 0, time.monotonic(), self.wire.through
        while True:
            limit = self.wire.through + LEAD
            while index < len(pending) and pending[index].gate <= limit:
                self._release(pending[index])
                index += 1
            if self.wire.final and index == len(pending):
                break
            if self.wire.through != seen:
                seen, last_change = self.wire.through, time.monotonic()
            elif time.monotonic() - last_change > STALL_S:
                self.run.stall = (
                    f"the candidate promised nothing past tick {self.wire.through} for {STALL_S:.0f} s "
                    f"({index} of {len(pending)} recorded inputs released)"
                )
                return
            if self._exited():
                return
            self.wire.wait(0.2)
        self.wire.declare_done()
        if not self.plan.is_clock:
            self._wait_for(lambda: self.plan.module in self.wire.done.put, 10.0)

    # ----- realtime -------------------------------------------------------------------
    def _play_realtime(self) -> None:
        ticks = self.run.ticks
        events = self.plan.realtime_steps(ticks)
        self.run.played_at = time.monotonic()
        if self.plan.is_clock:
            self._follow_candidate_clock(events)
            return
        start, index, clock_tick = time.monotonic(), 0, 0
        while clock_tick <= ticks or index < len(events):
            now = int((time.monotonic() - start) * 1000.0)
            while clock_tick <= min(now, ticks):
                self.wire.publish(self.plan.mind.clock, "clock", clock_tick, {"rate": 1.0, "every": CLOCK_EVERY})
                self.run.sent += 1
                self.run.clock_tick = clock_tick
                clock_tick += CLOCK_EVERY
            while index < len(events) and events[index].message.tick <= now:
                self._release(events[index])
                index += 1
            if self._exited():
                return
            time.sleep(0.001)
        end = start + (ticks + 300) / 1000.0
        while time.monotonic() < end and not self._exited():
            time.sleep(0.02)

    def _follow_candidate_clock(self, events: list) -> None:
        """The candidate owns time: release each recorded input when its pace reaches the input's tick."""
        index = 0
        while self.proc is not None and self.proc.poll() is None:
            clock = self.wire.clock
            if clock is not None:
                tick, at, rate, every = clock
                now = tick + min(int((time.monotonic() - at) * 1000.0 * rate), every)
                while index < len(events) and events[index].message.tick <= now:
                    self._release(events[index])
                    index += 1
            time.sleep(0.001)

    # ----- the end ----------------------------------------------------------------------
    def _end(self) -> None:
        self.run.ended_at = time.monotonic()
        if self.proc is None:
            return
        if self.plan.is_clock and not self.run.stall:  # the clock module ends the run itself
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(EXIT_TIMEOUT_S)
        if self.proc.poll() is not None:
            self.run.exited_before_signal = True
            self.run.exit_code = self.proc.returncode
            self.run.last_words = self.log_tail(8)
            return
        self._wait_for(self._counted_everything, HEALTH_WAIT_S)
        self.run.signalled_at = time.monotonic()
        os.killpg(self.proc.pid, signal.SIGTERM)
        try:
            self.run.exit_code = self.proc.wait(EXIT_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self.run.exit_code = None
        self._wait_for(lambda: False, 0.3)  # the last health on its way

    def _counted_everything(self) -> bool:
        """A health message has come that counts every message the harness sent."""
        health = self.plan.key(self.plan.module, "health")
        for item in reversed(self.wire.snapshot()):
            if item.key == health:
                try:
                    body = msgpack.unpackb(item.payload, raw=False)["body"]
                except Exception:
                    return False
                return body.get("msgs_in") == self.run.sent
        return False

    def _wait_for(self, condition, timeout: float) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if condition():
                return True
            self.wire.wait(min(0.1, max(end - time.monotonic(), 0.0)))
        return condition()

    def _exited(self) -> bool:
        return self.proc is not None and self.proc.poll() is not None

    def _kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait()

    def log_tail(self, lines: int = 15) -> str:
        """The end of what the candidate printed."""
        text = self.run.log.read_text(errors="replace") if self.run.log.exists() else ""
        return "\n".join("  | " + line for line in text.splitlines()[-lines:])

