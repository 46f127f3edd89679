"""Every process stops on SIGTERM and on SIGINT, whatever it is waiting for.

Honcho sends SIGTERM and SIGKILLs 5 s later; a process that ignores the signal while it waits
(for a router that is down, for the rest of the mind, for a lockstep promise) outlives its
supervisor as an orphan. Each state is reached for real, and each signal sent in it. The times
are printed; the bound asserted is honcho's 5 s, since a loaded machine slows an exit.

Recipes run: none: each process started from its Procfile line and signalled.
"""

from __future__ import annotations

import signal

import pytest

from tests.support.mind import Mind, procfile
from tests.support.procs import (
    free_port_base,
    mind_env,
    start,
    stop_timed,
    stopped_once_said,
    unreachable_router,
    wait_for_line,
)

pytestmark = pytest.mark.e2e

SIGNALS = [signal.SIGTERM, signal.SIGINT]
BOUND_S = 5.0  # honcho's grace before SIGKILL


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_every_process_waiting_for_its_router_stops_on_a_signal(tmp_path, signum):
    """A client whose router is not there: each process says what it waits for, and stops when told."""
    env = mind_env(free_port_base(9), ZENOH_CONFIG=str(unreachable_router(tmp_path)), LIDA_AGENT="signals",
                   LIDA_STORE=str(tmp_path / "store"), LIDA_LOG_LEVEL="INFO")
    started = {name: start(command, env, tmp_path / f"{name}.log") for name, command in procfile().items()}
    try:
        for name, (_, lines) in started.items():
            wait_for_line(lines, "waiting for Zenoh to connect (client of tcp/127.0.0.1:", 60, name)
        times = {name: stop_timed(proc, signum) for name, (proc, _) in started.items()}
    finally:
        for proc, _ in started.values():
            if proc.poll() is None:
                proc.kill()
    print({name: f"{seconds:.2f} s rc {code}" for name, (seconds, code) in times.items()})
    assert all(code == 0 for _, code in times.values()), times
    assert all(seconds < BOUND_S for seconds, _ in times.values()), times


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_a_module_waiting_at_the_barrier_stops_on_a_signal(tmp_path, signum):
    """The rest of the mind never comes: the module says whom it waits for, and stops when told."""
    mind = Mind(tmp_path, LIDA_PACING="lockstep", LIDA_LOG_LEVEL="INFO")
    try:
        mind.start("perception")
        mind.said("perception", "perception: waiting for sim", timeout=60)
        seconds, code = stop_timed(mind.procs["perception"], signum)
    finally:
        mind.close()
    print(f"perception at the barrier: {seconds:.2f} s, rc {code}")
    assert code == 0 and seconds < BOUND_S


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_modules_waiting_on_a_lockstep_promise_stop_on_a_signal(tmp_path, signum):
    """The SMS frozen (SIGSTOP) mid-run: the sim waits for its promise; told to stop, it stops, and so do the others."""
    mind = Mind(tmp_path, LIDA_PACING="lockstep", LIDA_TICKS="0", LIDA_LOG_LEVEL="INFO")
    try:
        mind.start_all()
        mind.wait(lambda: mind.through() > 500, 120, "the lockstep mind under way")
        mind.procs["sms"].send_signal(signal.SIGSTOP)
        mind.said("sim", "still waiting for", timeout=60)
        times = {name: stop_timed(proc, signum) for name, proc in mind.procs.items() if name != "sms"}
        mind.procs["sms"].send_signal(signal.SIGCONT)
        times["sms"] = stop_timed(mind.procs["sms"], signum)
    finally:
        for proc in mind.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGCONT)
        mind.close()
    print({name: f"{seconds:.2f} s rc {code}" for name, (seconds, code) in times.items()})
    assert all(code == 0 for _, code in times.values()), times
    assert all(seconds < BOUND_S for seconds, _ in times.values()), times


@pytest.mark.parametrize("first, second", [(signal.SIGTERM, signal.SIGINT), (signal.SIGINT, signal.SIGTERM)],
                         ids=["TERM-then-INT", "INT-then-TERM"])
def test_the_recorder_signalled_again_while_it_finishes_its_file_still_finishes_it(tmp_path, first, second):
    """The second signal lands while the recorder flushes (its 0.3 s of listening, the summary): it goes on
    finishing, exits 0 and leaves a finished file, well inside honcho's 5 s."""
    from lida.recordings.reader import finished  # noqa: PLC0415

    recording = tmp_path / "run.mcap"
    env = mind_env(free_port_base(9), LIDA_RECORDING=str(recording), LIDA_AGENT="signals", LIDA_LOG_LEVEL="INFO")
    seconds, code = stopped_once_said(procfile()["recorder"], env, tmp_path / "recorder.log",
                                      "recording lida/signals/** to", second, before=(first, "finishing the recording"))
    print(f"recorder, {signal.Signals(second).name} while finishing: gone {seconds:.2f} s after it, rc {code}")
    assert code == 0 and seconds < BOUND_S
    assert finished(recording)
