"""`lida bench --recordings N`: does every run of `lida run` (honcho) leave its recording behind?

Honcho stops the set when the clock module exits and SIGKILLs what has not stopped 5 s after
SIGTERM. A recorder that is behind (lockstep runs as fast as the machine allows; a CPU-bound
process beside the mind slows the recorder most) used to be killed mid-write. This runs the
grip N times in each pacing beside a CPU hog, each through `lida run` as a user would, and
sorts each recording: finished (its summary written), recovered (cut short, mended by
`lida recover`, how many messages kept) or lost (nothing readable).
"""

from __future__ import annotations

import subprocess
import tempfile
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from lida.launch import LIDA, mind_env
from lida.recordings.export import recover
from lida.recordings.reader import finished, metadata, read
from services.runtime.paths import ROOT
from services.runtime.settings import Settings
from services.runtime.wiring import wiring
from services.runtime.zenoh_session import free_port_base

AGENT = "survival"
RUN_TIMEOUT_S = 300.0


@dataclass
class Survival:
    """What one run left behind."""

    pacing: str
    seed: int
    verdict: str  # finished | recovered | lost
    messages: int
    complete: bool
    folder: str


def run_once(pacing: str, seed: int, ticks: int) -> Survival:
    """One `lida run` of the grip; its recording sorted."""
    folder = Path(tempfile.mkdtemp(prefix="lida-survival-"))
    path = folder / "run.mcap"
    settings = Settings(pacing=pacing, ticks=ticks, seed=seed, recording=str(path), store=str(folder / "store"),
                        agent=AGENT, log_level="WARNING", zenoh_port=free_port_base(len(wiring().processes)))
    with open(folder / "run.log", "wb") as log:
        subprocess.run([str(LIDA), "run"], env=mind_env(settings), cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                       timeout=RUN_TIMEOUT_S, check=False)
    return Survival(pacing, seed, *_sort(path), folder=str(folder))


def _sort(path: Path) -> tuple[str, int, bool]:
    """(verdict, messages kept, complete) of a recording."""
    if not path.exists():
        return "lost", 0, False
    if finished(path):
        complete = metadata(path).get("lida.gaps", {}).get("complete") == "true"
        return "finished", sum(1 for _ in read(path)), complete
    mended = path.with_name("mended.mcap")
    try:
        recover(path, mended)
        return "recovered", sum(1 for _ in read(mended)), False
    except Exception:  # noqa: BLE001 - anything unreadable is a lost recording, and counted so
        return "lost", 0, False


def survival(runs: int, ticks: int) -> dict[str, Any]:
    """`runs` grips in each pacing beside a CPU hog; the counts of each verdict, printed as they come."""
    from .speed import CpuHog  # noqa: PLC0415 - bench imports this module for its command

    report: dict[str, Any] = {}
    for pacing in ("lockstep", "realtime"):
        print(f"{pacing}: {runs} runs of `lida run` ({ticks} ticks of the grip) beside a CPU-bound process", flush=True)
        results = []
        for seed in range(1, runs + 1):
            with CpuHog():
                result = run_once(pacing, seed, ticks)
            results.append(result)
            state = "complete" if result.complete else "incomplete"
            print(f"  seed {seed:2d}: {result.verdict}, {result.messages} messages"
                  + (f" ({state})" if result.verdict == "finished" else f" (files in {result.folder})"), flush=True)
        counts = Counter(r.verdict for r in results)
        print(f"  {pacing}: {counts['finished']} finished, {counts['recovered']} recovered, {counts['lost']} lost "
              f"of {runs}", flush=True)
        report[pacing] = {"counts": dict(counts), "runs": [asdict(r) for r in results]}
    return report
