"""`lida top`: the state it folds from the wire, its textual view (headless), and a real mind watched read only."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lida.live.top import STALE_S, TopState, make_app, render_text, row_cells, subscriptions
from services.runtime.envelope import Message, decode, encode
from services.runtime.wiring import wiring

PROCESSES = wiring().processes

# Bodies as a realtime grip run publishes them (copied from a recording of one).
BROADCAST = {
    "coalition": {
        "codelet": "attend_target",
        "nodes": [{"built_by": "target", "object": "object", "size": "small", "width": 0.025, "activation": 1.0,
                   "id": "grasp_target"}],
        "activation": 0.94,
    },
    "trigger": "aggregate",
    "number": 16,
}
BEHAVIOR = {"id": "grip-0", "scheme": "grip", "action": "grip", "context": ["grasp_target"], "result": ["holding"],
            "bindings": {"object": "object", "size": "small", "width": 0.025}, "activation": 0.6855}
MOTOR = {"commands": [{"motor": "joint1", "value": 0.895}, {"motor": "gripper", "value": 0.0}], "plan": "grip",
         "module": "hoist", "modules": {"arm": "hoist", "hand": "grab"}}
ESTIMATE = {"frame_tick": 1640, "plan": "grip", "estimation": "none", "eta": 1.0, "sensed": [0.91, 0.82, 1.41],
            "predicted": [0.9, 0.76, 1.48], "estimate": [0.9, 0.76, 1.48], "gain": [0.0, 0.0, 0.0],
            "hand": [0.289, 0.074], "moves": 58, "stopped": False}
TRUTH = {"tips": [[0.28, 0.02, 0.0], [0.28, -0.02, 0.0]], "hand": [0.2824, 0.0, 0.0119], "aperture": 0.0293,
         "object": [0.32, 0.0, 0.1125], "object_rise": 0.0726, "object_held": True, "object_lifted": True,
         "joints": {"joint1": 1.0799, "joint2": 0.9796, "joint3": 1.0398}, "trial": 0}


def health(steps: int, tick: int, lag: int = 0, invalid: int = 0, dropped: int = 0) -> dict:
    return {"pacing": "realtime", "tick": tick, "steps": steps, "msgs_in": 10, "msgs_out": 20, "invalid": invalid,
            "dropped": dropped, "tick_lag": lag, "skipped": 0, "wait_ms": 12.5}


def wire(module: str, channel: str, schema: str, body: dict, tick: int, seq: int = 0, agent: str = "a1") -> Message:
    """A message as the receiver has it: encoded by the envelope, decoded with its key."""
    version = 2 if schema == "ground_truth" else 1
    payload = encode(Message(schema, version, module, seq, tick, body))
    return decode(payload, f"lida/{agent}/{module}/{channel}")


def fed_state() -> TopState:
    """Every process alive with two healths a second apart, and one message of each shown kind."""
    state = TopState("a1", PROCESSES)
    for name in PROCESSES:
        state.token_key(f"lida/a1/alive/{name}", True, 10.0)
    for i, name in enumerate(n for n in PROCESSES if n != "recorder"):
        per_s = 1000 if name == "sim" else 100
        state.fold(wire(name, "health", "health", health(per_s, 1000 + i), 1000 + i), at=10.0)
        state.fold(wire(name, "health", "health", health(2 * per_s, 2000 + i, lag=i, invalid=i), 2000 + i, 1), 11.0)
    state.fold(wire("global_workspace", "broadcast", "broadcast", BROADCAST, 1324), 11.0)
    state.fold(wire("procedural", "behavior", "behavior", BEHAVIOR, 375), 11.0)
    state.fold(wire("sms", "motor", "motor_commands", MOTOR, 1652), 11.0)
    state.fold(wire("sms", "estimate", "estimate", ESTIMATE, 1652), 11.0)
    state.fold(wire("sim", "truth", "ground_truth", TRUTH, 1700), 11.0)
    return state


# ---- the state


def test_every_process_of_the_mind_has_a_row_before_anything_is_heard():
    state = TopState("a1", PROCESSES)
    rows = state.snapshot_rows(0.0)
    assert [r["name"] for r in rows] == PROCESSES
    assert all(r["alive"] is None and r["rate"] is None and r["tick"] is None for r in rows)
    text = render_text(state, 0.0)
    assert "none since lida top joined" in text and "no ground truth since lida top joined" in text


def test_health_gives_the_step_rate_tick_lag_invalid_and_dropped():
    state = fed_state()
    rows = {r["name"]: r for r in state.snapshot_rows(11.5)}
    assert rows["sim"]["rate"] == pytest.approx(1000.0)
    assert rows["sms"]["rate"] == pytest.approx(100.0)
    assert rows["perception"]["lag"] == 2 and rows["perception"]["invalid"] == 2
    assert rows["sim"]["tick"] == 2000 and rows["sim"]["pacing"] == "realtime"
    assert rows["recorder"]["rate"] is None  # the recorder publishes no health
    assert all(r["alive"] is True for r in rows.values())
    assert row_cells(rows["sim"])[:5] == ("sim", "yes", "realtime", "2000", "1000.0")


def test_one_health_gives_no_rate_and_a_silent_module_shows_none():
    state = TopState("a1", ["sms"])
    state.fold(wire("sms", "health", "health", health(100, 100), 100), at=5.0)
    assert state.snapshot_rows(5.5)[0]["rate"] is None
    state.fold(wire("sms", "health", "health", health(200, 200), 200, 1), at=6.0)
    assert state.snapshot_rows(6.5)[0]["rate"] == pytest.approx(100.0)
    assert state.snapshot_rows(6.0 + STALE_S + 0.1)[0]["rate"] == 0.0  # no health for a while: not stepping


def test_a_process_started_again_starts_its_rate_again():
    state = TopState("a1", ["sms"])
    for at, steps in ((1.0, 100), (2.0, 200), (3.0, 5), (4.0, 55)):
        state.fold(wire("sms", "health", "health", health(steps, steps), steps), at=at)
    assert state.snapshot_rows(4.0)[0]["rate"] == pytest.approx(50.0)


def test_a_token_that_goes_away_shows_the_process_gone():
    state = fed_state()
    state.token_key("lida/a1/alive/sms", False, 12.0)
    state.token_key("lida/other/alive/sim", False, 12.0)  # another agent's: not ours
    state.token_key("lida/a1/done/sim", False, 12.0)  # not a liveliness token of a process
    rows = {r["name"]: r for r in state.snapshot_rows(12.0)}
    assert rows["sms"]["alive"] is False and rows["sim"]["alive"] is True
    assert row_cells(rows["sms"])[1] == "GONE"


def test_cognition_the_sms_and_the_world_from_the_last_messages():
    state = fed_state()
    assert state.conscious() == (
        "#16 (aggregate) at tick 1324: attend_target 0.94: grasp_target 1.00 {object: object, size: small, "
        "width: 0.025}"
    )
    assert state.behavior() == (
        "grip (scheme grip, grip-0) at tick 375, activation 0.69, bindings object=object size=small width=0.025"
    )
    assert state.sms() == (
        "plan grip, module hoist (arm: hoist, hand: grab) at tick 1652; estimate of grip: none, moves 58"
    )
    world = state.world()
    assert world[0] == "tick 1700: joints joint1 1.080  joint2 0.980  joint3 1.040 rad"
    assert "hand (0.282, 0.000, 0.012) m, aperture 0.029 m" in world
    assert "object height 0.113 m (rise +0.073), held yes, lifted yes" in world
    assert state.newest_tick() == 2006


def test_a_stopped_plan_shows_stopped():
    state = fed_state()
    state.fold(wire("sms", "estimate", "estimate", {**ESTIMATE, "stopped": True}, 1800, 1), 12.0)
    assert state.sms().startswith("plan grip (stopped), module hoist")


def test_bodies_of_an_unexpected_shape_are_shown_as_they_come_never_raised():
    state = TopState("a1", PROCESSES)
    odd = [
        wire("global_workspace", "broadcast", "broadcast", {"coalition": "x", "trigger": 3}, 5),
        wire("procedural", "behavior", "behavior", {"bindings": [1]}, 5),
        wire("sms", "motor", "motor_commands", {"commands": "x", "modules": 4}, 5),
        wire("sim", "truth", "ground_truth", {"hand": ["a"], "object": None, "joints": 3}, 5),
        wire("sms", "health", "health", {"steps": "many", "tick": True}, 5),
        wire("sms", "priming", "priming", {"plans": [{"plan": "point", "state": "ready", "tension": 0.5}, 3]}, 5),
    ]
    for m in odd:
        state.fold(m, 1.0)
    render_text(state, 1.0)
    assert state.world() == ["tick 5: object: none"]
    assert "priming point ready tension 0.500" in state.sms()


def test_it_listens_to_health_and_the_step_messages_of_the_shown_channels_only():
    keys = subscriptions("lida/a1", wiring())
    assert "lida/a1/*/health" in keys and "lida/a1/sim/clock" in keys
    for module in ("global_workspace", "procedural", "sms", "sim"):  # broadcast, behavior, motor and estimate, truth
        assert f"lida/a1/{module}/step" in keys
    assert "lida/a1/sensory_memory/step" not in keys  # features and dorsal: nothing lida top shows


def test_the_snapshot_has_every_row_and_panel():
    text = render_text(fed_state(), 11.5)
    lines = text.splitlines()
    assert lines[0] == "lida top: agent a1, tick 2006"
    for name in PROCESSES:
        assert any(line.startswith(name + " ") for line in lines), name
    for head in ("conscious ", "behavior ", "sms ", "world "):
        assert any(line.startswith(head) for line in lines), head


# ---- the textual view, headless


def cells(table, key: str) -> list[str]:  # noqa: ANN001 - DataTable
    return [str(cell) for cell in table.get_row(key)]


def test_the_app_shows_each_process_and_one_whose_token_goes_away_as_gone():
    from textual.widgets import DataTable, Static

    async def scenario() -> None:
        state = fed_state()
        now = [11.5]
        app = make_app(state, refresh=0.05, clock=lambda: now[0])
        async with app.run_test(size=(150, 40)) as pilot:
            await pilot.pause()
            table = app.query_one("#modules", DataTable)
            assert [str(k.value) for k in table.rows] == PROCESSES
            assert [str(c.label) for c in table.columns.values()][:3] == ["process", "alive", "pacing"]
            for name in PROCESSES:
                assert cells(table, name)[1] == "yes", name
            assert cells(table, "sim")[3:5] == ["2000", "1000.0"]
            assert cells(table, "recorder")[4] == "-"
            cognition = str(app.query_one("#cognition", Static).content)
            assert "attend_target" in cognition and "grip (scheme grip" in cognition and "module hoist" in cognition
            assert "object height 0.113 m" in str(app.query_one("#world", Static).content)

            state.token("sms", False)
            now[0] = 11.5 + STALE_S + 1
            await pilot.pause(0.2)
            assert cells(table, "sms")[1] == "GONE"
            assert cells(table, "sms")[4] == "0.0"
            assert cells(table, "sim")[1] == "yes"
            state.token("newcomer", True)  # a process the wiring does not name gets a row too
            await pilot.pause(0.2)
            assert cells(table, "newcomer")[1] == "yes"
            await pilot.press("q")
            await pilot.pause()
            assert not app.is_running

    asyncio.run(scenario())


def test_ctrl_c_quits_the_app():
    async def scenario() -> None:
        app = make_app(TopState("a1", PROCESSES), refresh=0.05)
        async with app.run_test() as pilot:
            await pilot.pause()
            await pilot.press("ctrl+c")
            await pilot.pause()
            assert not app.is_running

    asyncio.run(scenario())


def test_the_command_line():
    from lida.live.top import parser

    args = parser().parse_args(["--once"])
    assert args.once == 3.0 and args.refresh == 0.25 and args.agent is None
    assert parser().parse_args(["--once", "1.5", "--agent", "b2", "--refresh", "1"]).once == 1.5
    with pytest.raises(SystemExit):
        parser().parse_args(["--refresh", "0"])


# ---- a real mind, watched


ROOT = Path(__file__).resolve().parents[2]
# top listens from the mind's start (it must hear the one behavior, sent 0.4 s after the barrier) for long enough
# for the mind to start on a loaded machine (up to ~15 s seen) and send two healths; the mind runs on after that.
TOP_LISTENS_S = 20
MIND_TICKS = 26000


@pytest.fixture(scope="module")
def watched(tmp_path_factory):
    """A realtime grip under `lida run`, and `lida top --once` started beside it (before the first behavior)."""
    from tests.support.procs import free_port_base, mind_env, stop_gently

    folder = tmp_path_factory.mktemp("top")
    recording = folder / "run.mcap"
    env = mind_env(free_port_base(9), LIDA_AGENT=f"top{os.getpid()}", LIDA_PACING="realtime",
                   LIDA_TICKS=str(MIND_TICKS), LIDA_RECORDING=str(recording), LIDA_STORE=str(folder / "store"))
    bin_dir = Path(sys.executable).parent
    log = open(folder / "honcho.log", "w")  # noqa: SIM115 - closed below
    mind = subprocess.Popen([str(bin_dir / "lida"), "run"], cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    try:
        top = subprocess.run([str(bin_dir / "lida"), "top", "--once", str(TOP_LISTENS_S)], cwd=ROOT, env=env,
                             capture_output=True, text=True, timeout=TOP_LISTENS_S + 60)
        mind_rc = mind.wait(180)
    finally:
        if mind.poll() is None:
            os.killpg(mind.pid, signal.SIGTERM)
            stop_gently(mind)
        log.close()
    return top, mind_rc, (folder / "honcho.log").read_text(), recording


@pytest.mark.e2e
def test_top_once_shows_every_module_alive_and_stepping(watched):
    top, _, honcho, _ = watched
    assert top.returncode == 0, top.stdout + top.stderr + honcho[-3000:]
    lines = top.stdout.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("process "))
    end = lines.index("", head)
    rows = {line.split()[0]: line.split() for line in lines[head + 1 : end]}
    shown = {line.split()[0]: line for line in lines[end + 1 :] if line.split()}
    assert set(rows) == set(PROCESSES), top.stdout
    for name, row in rows.items():
        assert row[1] == "yes", top.stdout
        if name != "recorder":
            assert row[2] == "realtime" and float(row[4]) > 0, top.stdout
            assert row[7] == "0" and row[8] == "0", top.stdout  # nothing invalid, nothing dropped
    assert "attend_" in shown["conscious"], top.stdout
    assert shown["behavior"].split()[1] == "grip", top.stdout
    assert shown["sms"].split(maxsplit=1)[1].startswith("plan grip"), top.stdout
    assert "object height" in top.stdout and "joint1" in top.stdout


@pytest.mark.e2e
def test_the_watched_mind_was_not_disturbed(watched):
    from lida.recordings.reader import metadata

    top, mind_rc, honcho, recording = watched
    assert mind_rc == 0, honcho[-3000:]
    for name in PROCESSES:
        assert f"{name}.1 stopped (rc=0)" in honcho, honcho[-3000:]
    meta = metadata(recording)
    assert meta["lida.gaps"]["complete"] == "true", meta["lida.gaps"]


@pytest.mark.e2e
def test_the_state_folds_the_watched_run_s_recording(watched):
    """Every recorded message of the real run through the state: what it shows at the end."""
    from lida.recordings.reader import read

    recording = watched[3]
    state = TopState("x", PROCESSES)
    start = time.monotonic()
    for i, record in enumerate(read(recording)):
        state.fold(record.message, at=start + i * 1e-4)
    rows = {r["name"]: r for r in state.snapshot_rows(start)}
    assert rows["sim"]["tick"] == MIND_TICKS and rows["sim"]["invalid"] == 0
    assert all(state.rows[m].steps for m in PROCESSES if m != "recorder")
    assert state.conscious().startswith("#") and state.behavior().startswith("grip ")
    assert state.sms().startswith("plan grip")
    assert any(line.startswith("object height") for line in state.world())
