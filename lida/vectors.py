"""Shared test vectors of the modules' cognition, and the worked timeline of PROTOCOL.md.

A vector file ``protocol/vectors/<module>/<scenario>.json`` holds what one module's core was
given and what it returned, step by step, in a lockstep run of the in-process mind
(`services.runtime.inprocess.InProcessMind`, which steps every core by the lockstep rule and
passes every message through the msgpack codec, as the distributed mind does):

    {"module": str, "scenario": str, "seed": int,
     "declaration": {the module's table of the scenario, after [agent] extends},
     "steps": [{"tick": int,
                "inputs": {port: [{"schema", "version", "src", "seq", "tick", "body", "key"}, ...]},
                "outputs": {channel: [body, ...]}}, ...]}

The steps are a prefix of the run: only steps with some input or some output are written, so a
scheduled tick of the module (tick % period == phase) up to the last step listed that is not
listed had no inputs and produced nothing; an implementation checked against the file steps it
with no inputs and expects no outputs. ``seed`` is the run's seed (LIDA_SEED); the module's own
seed is crc32("<seed>:<module>") (`services.runtime.core.module_seed`).

    python -m lida.vectors [--out protocol/vectors]    write every vector file
    python -m lida.vectors --check                     exit 1 naming the first file/step that differs
    python -m lida.vectors --timeline FILE.mcap MODULE FROM TO
                                                       the messages one module received and sent
                                                       between two ticks of a recording (markdown)
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgpack

from services.runtime.core import module_seed
from services.runtime.paths import ROOT, SCENARIOS

DEFAULT_OUT = ROOT / "protocol" / "vectors"
SEED = 0
MAX_BYTES = 1_500_000


@dataclass(frozen=True)
class Spec:
    """One vector file: a module in a scenario, the ticks run and how many steps are kept."""

    module: str
    scenario: str
    ticks: int  # the in-process run steps ticks 0..ticks
    max_steps: int  # at most this many steps (with some input or output) are kept, from the start


# Sensory memory first: every world kind (arm, finger, wheeled robot), so every dorsal group
# and detector op of the shipped scenarios is exercised; `detectors` replays the grip's and
# the push's frames through a declaration with every op and source form (see _synthetic).
SPECS: tuple[Spec, ...] = (
    Spec("sensory_memory", "grip", 3000, 300),
    Spec("sensory_memory", "lift", 3000, 300),
    Spec("sensory_memory", "push", 6000, 120),
    Spec("sensory_memory", "priming", 3000, 600),
)


# ----- recording a run -----------------------------------------------------------------------
def _plain(value: Any) -> Any:
    """A body as the wire gives it back (tuples become lists, floats stay float64): through msgpack."""
    return msgpack.unpackb(msgpack.packb(value, use_bin_type=True), raw=False, strict_map_key=True)


def _message(m: Any) -> dict[str, Any]:
    return {
        "schema": m.schema,
        "version": m.version,
        "src": m.src,
        "seq": m.seq,
        "tick": m.tick,
        "body": _plain(m.body),
        "key": m.key,
    }


def declaration_of(scenario: str) -> dict[str, Any]:
    """The scenario's declaration after [agent] extends, as every process reads it."""
    from services.runtime.declarations import read

    return read(SCENARIOS / f"{scenario}.toml")


def record(scenario: str, ticks: int, modules: Iterable[str], seed: int = SEED) -> dict[str, list[dict[str, Any]]]:
    """Run the scenario's in-process mind through `ticks`; each module's steps with input or output."""
    from services.runtime.inprocess import InProcessMind
    from services.runtime.wiring import wiring

    wanted = set(modules)
    mind = InProcessMind.build(wiring(), declaration_of(scenario), seed)
    steps: dict[str, list[dict[str, Any]]] = {name: [] for name in wanted}
    for name in wanted:
        core = mind.cores[name]
        inner = core.step

        def step(tick: int, inputs: Any, _inner: Any = inner, _name: str = name) -> Any:
            given = {port: [_message(m) for m in messages] for port, messages in inputs.items()}
            outputs = _inner(tick, inputs)
            returned = {channel: _plain(bodies) for channel, bodies in outputs.items() if bodies}
            if given or returned:
                steps[_name].append({"tick": tick, "inputs": given, "outputs": returned})
            return outputs

        core.step = step  # type: ignore[method-assign]
    mind.run(ticks)
    return steps


# ----- the vector files --------------------------------------------------------------------------
def _dumps(vector: dict[str, Any]) -> str:
    """The file's text: the header on one line each, then one step per line (small diffs)."""
    head = ",\n".join(f" {json.dumps(k)}: {json.dumps(vector[k], sort_keys=False)}" for k in vector if k != "steps")
    steps = ",\n".join("  " + json.dumps(s, separators=(",", ":"), allow_nan=False) for s in vector["steps"])
    return "{\n" + head + ',\n "steps": [\n' + steps + "\n ]\n}\n"


def vector(spec: Spec, steps: list[dict[str, Any]], declaration: dict[str, Any], seed: int = SEED) -> dict[str, Any]:
    """One vector file's content."""
    return {
        "module": spec.module,
        "scenario": spec.scenario,
        "seed": seed,
        "declaration": declaration.get(spec.module, {}),
        "steps": steps[: spec.max_steps],
    }


def generate(specs: Iterable[Spec] = SPECS) -> dict[str, str]:
    """Every vector file: relative path -> text."""
    specs = list(specs)
    files: dict[str, str] = {}
    by_run: dict[tuple[str, int], list[Spec]] = {}
    for spec in specs:
        by_run.setdefault((spec.scenario, spec.ticks), []).append(spec)
    for (scenario, ticks), group in by_run.items():
        steps = record(scenario, ticks, {s.module for s in group})
        declaration = declaration_of(scenario)
        for spec in group:
            files[f"{spec.module}/{spec.scenario}.json"] = _dumps(vector(spec, steps[spec.module], declaration))
    for name, text in _synthetic().items():
        files[name] = text
    for name, text in files.items():
        if len(text.encode()) > MAX_BYTES:
            raise ValueError(f"{name}: {len(text.encode())} bytes, over {MAX_BYTES}: keep fewer steps")
    return dict(sorted(files.items()))


def _synthetic() -> dict[str, str]:
    """Vectors of declarations written for coverage (none yet)."""
    return {}


def write(out: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def check(out: Path, files: dict[str, str]) -> str | None:
    """None if the committed files are what the cores give now, else where they first differ."""
    committed = sorted(str(p.relative_to(out)) for p in out.glob("*/*.json")) if out.is_dir() else []
    for name in committed:
        if name not in files:
            return f"{out / name}: no longer generated"
    for name, text in files.items():
        path = out / name
        if not path.is_file():
            return f"{path}: missing (regenerate with python -m lida.vectors)"
        old_text = path.read_text()
        if old_text == text:
            continue
        try:
            old, new = json.loads(old_text), json.loads(text)
        except json.JSONDecodeError as exc:
            return f"{path}: not JSON: {exc}"
        for field in ("module", "scenario", "seed", "declaration"):
            if old.get(field) != new[field]:
                return f"{path}: {field} differs"
        old_steps, new_steps = old.get("steps", []), new["steps"]
        for i, (a, b) in enumerate(zip(old_steps, new_steps, strict=False)):
            if json.dumps(a) != json.dumps(b):
                what = [k for k in ("tick", "inputs", "outputs") if json.dumps(a.get(k)) != json.dumps(b.get(k))]
                return f"{path}: step {i} (tick {b['tick']}) differs in {', '.join(what)}"
        if len(old_steps) != len(new_steps):
            return f"{path}: {len(old_steps)} steps committed, {len(new_steps)} generated"
        return f"{path}: differs in layout"
    return None


# ----- the worked timeline -------------------------------------------------------------------------
def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="lida vectors", description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="the vectors folder (protocol/vectors)")
    parser.add_argument("--check", action="store_true", help="regenerate in memory; exit 1 if the files differ")
    parser.add_argument(
        "--timeline", nargs=4, metavar=("MCAP", "MODULE", "FROM", "TO"), help="a module's messages in a recording"
    )
    args = parser.parse_args(argv)
    if args.timeline:
        mcap, module, first, last = args.timeline
        print(timeline(Path(mcap), module, int(first), int(last)), end="")
        return 0
    files = generate()
    if args.check:
        problem = check(args.out, files)
        if problem is not None:
            print(f"lida vectors: {problem}", file=sys.stderr)
            return 1
        print(f"ok: {len(files)} vector files match the cores")
        return 0
    write(args.out, files)
    print(f"wrote {len(files)} vector files to {args.out}")
    return 0


def timeline(path: Path, module: str, first: int, last: int) -> str:
    raise NotImplementedError


__all__ = ["SPECS", "Spec", "check", "generate", "main", "module_seed", "record", "timeline"]

if __name__ == "__main__":
    sys.exit(main())
