"""`lida conformance MODULE -- COMMAND...`: does a program behave as that module of the mind?

The candidate runs as the only live module; the harness stands in for every other process
over real Zenoh, plays the module's inputs from a lockstep recording of the whole mind (made
here, once, if none is given) and checks what the candidate publishes: in lockstep its outputs,
watermarks and manifests exactly; in realtime the rules; in both its seqs, health, liveliness,
the start-up barrier, its survival of bad input and its exit on SIGTERM. PROTOCOL.md is the
contract it checks.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from lida.launch import LIDA, mind_env
from services.runtime.paths import ROOT
from services.runtime.settings import Settings
from services.runtime.zenoh_session import free_port_base

from . import checks
from .plan import Plan, PlanError, load
from .secure import SecureRouter, certificates
from .session import CandidateFailed, Session

REALTIME_TICKS = 3000
SHOWN = 6  # failures printed per pacing: the first ones say the most


def reference(scenario: str, ticks: int, seed: int, out: Path) -> Path:
    """A lockstep recording of the whole (Python) mind: the reference a candidate is held to."""
    path = out / f"reference-{Path(scenario).stem}-{ticks}-seed{seed}.mcap"
    if path.exists():
        return path
    out.mkdir(parents=True, exist_ok=True)
    print(f"conformance: recording the reference ({scenario}, lockstep, {ticks} ticks) to {path}", file=sys.stderr)
    with tempfile.TemporaryDirectory() as store:
        settings = Settings(scenario=scenario, pacing="lockstep", ticks=ticks, seed=seed,
                            recording=str(path.with_suffix(".part.mcap")), store=store, zenoh_port=free_port_base(16))
        done = subprocess.run([str(LIDA), "run"], env=mind_env(settings), cwd=ROOT, capture_output=True, text=True)
    if done.returncode != 0:
        raise PlanError(f"the reference run failed (exit {done.returncode}):\n{done.stderr[-2000:]}")
    path.with_suffix(".part.mcap").rename(path)
    return path


def run_pacing(plan: Plan, command: list[str], pacing: str, ticks: int, folder: Path,
               secure: Path | None = None) -> checks.Outcome:
    """One candidate run in one pacing, and its verdict (in the secure profile, with the certificates in `secure`)."""
    outcome = checks.Outcome(pacing)
    router = SecureRouter(secure, folder / "router") if secure is not None else None
    try:
        session = Session(plan, command, pacing, ticks, free_port_base(len(plan.mind.processes) + 1), folder, router)
        run = session.execute()
    except CandidateFailed as exc:
        outcome.failures.append(str(exc))
        return outcome
    finally:
        if router is not None:
            router.close()
    heard = checks.hear(plan, session.wire.snapshot())
    outcome.failures += checks.common(plan, run, heard, session.wire.alive)
    if pacing == "lockstep":
        outcome.failures += checks.lockstep(plan, run, heard, session.wire.done)
        compared = sum(len(v) for v in plan.outputs.values())
        outcome.figures.update(outputs=compared, watermarks=len(plan.watermarks), manifests=len(plan.manifests))
    else:
        failures, figures = checks.realtime(plan, run, heard)
        outcome.failures += failures
        outcome.figures.update(figures)
    outcome.figures["token after"] = f"{run.token_after_s:.2f} s"
    outcome.figures["played in"] = f"{run.ended_at - run.played_at:.1f} s"
    outcome.figures["bad inputs sent"] = len(run.invalid_sent)
    outcome.figures["hostile sent"] = ", ".join(run.hostile_sent) or "none"
    if not outcome.ok:
        outcome.figures["log"] = str(run.log)
    return outcome


#: The scenarios `lida conformance` runs a candidate through unless given one: every shipped one.
SHIPPED = ("grip", "lift", "push", "priming")


def behaviors(path: Path) -> list[str]:
    """The actions of the behaviors procedural memory selected in a recording, in the order first selected."""
    from lida.recordings.reader import read  # noqa: PLC0415 - only when reporting

    seen: dict[str, None] = {}
    for r in read(path):
        if r.topic.endswith("/procedural/behavior") and isinstance(r.message.body, dict):
            seen.setdefault(str(r.message.body.get("action")), None)
    return list(seen)


def main(module: str, command: list[str], recording: Path | None, pacings: list[str], ticks: int,
         scenario: str, seed: int, out: Path, secure: Path | None = None) -> int:
    """Run the candidate in each pacing of each scenario (every shipped one unless `scenario` or `recording`
    names one) and print the verdicts; 0 when it conforms in all."""
    if not command:
        print("lida conformance: give the candidate's command after --, e.g. "
              "lida conformance sensory_memory -- bin/native sensory_memory", file=sys.stderr)
        return 2
    if secure is not None:
        secure = certificates(secure)
    scenarios = list(SHIPPED) if recording is None and scenario == "all" else [scenario]
    failed = 0
    for name in scenarios:
        code = _scenario(module, command, recording, pacings, ticks, name, seed, out, secure)
        if code == 2:
            return 2
        failed += code
    if len(scenarios) > 1:
        print(f"conformance {module}: {'conforms' if not failed else 'does not conform'} in "
              f"{len(scenarios) - failed} of {len(scenarios)} scenarios ({', '.join(scenarios)})")
    return 1 if failed else 0


def _scenario(module: str, command: list[str], recording: Path | None, pacings: list[str], ticks: int,
              scenario: str, seed: int, out: Path, secure: Path | None) -> int:
    """One scenario's runs: 0 when the candidate conforms in each pacing, 1 when not, 2 when it cannot be run."""
    try:
        path = recording or reference(scenario, ticks, seed, out)
        plan = load(path, module, out)
    except PlanError as exc:
        print(f"lida conformance: {exc}", file=sys.stderr)
        return 2
    exercised = ", ".join(behaviors(path)) or "none"
    print(f"conformance {module}: {' '.join(command)}\n  reference {path} ({plan.run['scenario']}, "
          f"{plan.ticks} ticks, {sum(len(v) for v in plan.outputs.values())} outputs; behaviors selected: "
          f"{exercised})")
    if secure is not None:
        print(f"  in the secure profile: TLS, a router with access control, certificates in {secure}")
    failed = 0
    folder = out / (f"{module}-{Path(plan.scenario).stem}" if recording is None else module)
    for pacing in pacings:
        length = plan.ticks if pacing == "lockstep" else min(plan.ticks, REALTIME_TICKS)
        outcome = run_pacing(plan, command, pacing, length, Path(f"{folder}-{pacing}"), secure)
        figures = ", ".join(f"{k} {v}" for k, v in outcome.figures.items())
        print(f"  {pacing}: {'ok' if outcome.ok else 'FAILED'} ({figures})")
        for line in outcome.failures[:SHOWN]:
            print("    " + line.replace("\n", "\n    "))
        if len(outcome.failures) > SHOWN:
            print(f"    ... and {len(outcome.failures) - SHOWN} more")
        failed += not outcome.ok
    print(f"conformance {module}: {'conforms' if not failed else 'does not conform'} ({plan.run['scenario']})")
    return 1 if failed else 0
