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

    python -m lida.protocol.vectors [--out protocol/vectors]    write every vector file
    python -m lida.protocol.vectors --check                     exit 1 naming the first file/step that differs
    python -m lida.protocol.vectors --timeline FILE.mcap MODULE FROM TO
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
    # The grip's cognitive cycle end to end: the behavior reaches the SMS at tick 335-342, the
    # expectation codelet's initial, holding and final check points are broadcast by tick 1324.
    Spec("sim", "grip", 3000, 700),
    Spec("perception", "grip", 3000, 300),
    Spec("workspace", "grip", 3000, 300),
    Spec("global_workspace", "grip", 3000, 300),
    Spec("procedural", "grip", 3000, 300),
    Spec("sms", "grip", 3000, 300),
    # One more scenario each where it exercises more of the core.
    Spec("sim", "push", 6000, 250),
    Spec("perception", "push", 6000, 120),
    Spec("workspace", "push", 6000, 120),
    Spec("global_workspace", "lift", 6000, 600),
    Spec("procedural", "lift", 6000, 600),
    Spec("sms", "lift", 3000, 300),
    Spec("sms", "push", 6000, 120),
    Spec("sms", "priming", 3000, 600),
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


def replay(module: str, table: dict[str, Any], seed: int, steps: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A fresh core of `module`, built from its declaration table alone, stepped at every scheduled tick
    through the last of `steps` with their inputs (none at a tick not in them); its steps as in a file."""
    from services.runtime.declarations import build
    from services.runtime.envelope import Message
    from services.runtime.wiring import wiring

    core_cls = wiring()[module].core_class()
    core = core_cls(build(core_cls.Params, table, Path(f"<{module}>"), module), module_seed(seed, module))
    given = {s["tick"]: s["inputs"] for s in steps}
    out: list[dict[str, Any]] = []
    tick, last = core.first_tick(), max(given, default=-1)
    while tick <= last:
        raw = given.pop(tick, {})
        inputs = {
            port: [Message(m["schema"], m["version"], m["src"], m["seq"], m["tick"], m["body"], m["key"]) for m in ms]
            for port, ms in raw.items()
        }
        outputs = {channel: _plain(bodies) for channel, bodies in core.step(tick, inputs).items() if bodies}
        if raw or outputs:
            out.append({"tick": tick, "inputs": raw, "outputs": outputs})
        tick = core.next_step_tick(tick)
    core.stop()
    if given:
        raise ValueError(f"{module}: inputs at ticks it does not step: {sorted(given)[:5]}")
    return out


# Declarations written for coverage, over the inputs of a real run: every detector op and source
# form over each world's frames, and the behavior network over the lift's broadcasts.
def _detectors(*rows: tuple[Any, ...]) -> list[dict[str, Any]]:
    out = []
    for name, source, op, *thresholds in rows:
        row: dict[str, Any] = {"name": name, "source": source, "op": op}
        if op not in ("present", "value"):
            row["thresholds"] = list(thresholds)
        out.append(row)
    return out


SYNTHETIC: tuple[tuple[str, str, str, int, int, dict[str, Any]], ...] = (
    # (module, name, the scenario whose inputs it takes, ticks, max steps, what the table changes)
    (
        "sensory_memory",
        "detectors-arm",
        "lift",
        3000,
        300,
        {
            "detectors": _detectors(
                ("force", "wrist_force", "value"),
                ("force_z", "wrist_force.2", "value"),
                ("force_x_gt", "wrist_force.0", "gt", -0.5),
                ("joint_max", "joints.*", "value"),
                ("joint_prefix_lt", "joints.joint*", "lt", 1.0),
                ("aperture_outside", "aperture", "outside", 0.0, 0.04),  # 0.04 itself is outside: [a, b) is half open
                ("beam_lt_aperture_plus", "beam", "lt", "aperture + 0.001"),
                ("beam_gt_aperture_sci", "beam", "gt", "aperture - 3.5e-2"),
                ("beam_gt_feedback", "beam", "gt", "feedback.hand_z - 0.0"),
                ("hand_z", "feedback.hand_z", "value"),
                ("feedback_present", "feedback.*", "present"),
                ("stop", "stimuli:stop", "present"),
                ("nearest_distance_between", "vision.nearest.distance", "between", 0.0, 0.2),
                ("vision_count", "vision.count", "value"),
                ("touch_outside", "touch.*", "outside", 0, 0.1),
                ("ir_max", "ir.*", "value"),
                ("wrist_steady", "wrist_force", "steady", 0.5),
                ("hand_initial", "feedback.hand_z", "initial", 0.01),
                ("hand_moved", "feedback.*", "moved", 0.005),
                ("missing_value", "nothing.here", "value"),
                ("missing_lt", "nothing", "lt", 1),
                ("missing_present", "stimuli:nothing", "present"),
            )
        },
    ),
    (
        "sensory_memory",
        "detectors-wheeled",
        "push",
        6000,
        120,
        {
            "detectors": _detectors(
                ("front_lt", "distance.front_*", "lt", 0.2),
                ("nearest_any", "distance.*", "value"),
                ("front_left_anywhere", "*.front_left", "value"),
                ("bump", "bump", "present"),
                ("bump_gt", "bump", "gt", 0.5),
                ("distance_steady", "distance.*", "steady", 0.001),
                ("distance_initial", "distance.*", "initial", 0.01),
                ("distance_moved", "distance.*", "moved", 0.05),
                ("stuck_outside", "stuck", "outside", 0, 0.5),
            )
        },
    ),
    (
        "sensory_memory",
        "detectors-finger",
        "priming",
        3000,
        600,
        {
            "detectors": _detectors(
                ("display_max", "display.*", "value"),
                ("red_any", "display.red_*", "gt", 0.5),
                ("ur_x", "places.ur_x", "value"),
                ("finger_x_between", "finger.x", "between", "places.dl_x - 0.01", "places.ur_x + 0.01"),
                ("finger_steady", "finger.*", "steady", 0.0005),
                ("finger_home", "finger.*", "initial", 0.002),
                ("finger_moved", "finger.*", "moved", 0.01),
            )
        },
    ),
    (
        "procedural",
        "lift-behavior_network",
        "lift",
        6000,
        600,
        {"selection": "behavior_network", "behavior_network": {"goals": ["holding"], "protected_goals": ["stop"]}},
    ),
)


def _synthetic() -> dict[str, str]:
    """The coverage vectors: a real run's inputs to the module, replayed through the changed declaration."""
    files = {}
    for module, name, scenario, ticks, max_steps, change in SYNTHETIC:
        recorded = record(scenario, ticks, [module])[module]
        table = {**declaration_of(scenario).get(module, {}), **change}
        steps = replay(module, table, SEED, recorded)
        spec = Spec(module, name, ticks, max_steps)
        files[f"{module}/{name}.json"] = _dumps(vector(spec, steps, {module: table}))
    return files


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
            return f"{path}: missing (regenerate with python -m lida.protocol.vectors)"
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


def _short(value: Any) -> str:
    """A number as the table shows it (floats to 6 significant digits)."""
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ", ".join(_short(v) for v in value) + "]"
    return str(value)


def _cut(text: str, limit: int = 110) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def summary(schema: str, body: dict[str, Any]) -> str:
    """One line saying what a body holds (the timeline's last column)."""
    if schema == "watermark":
        return f"through {body['through']}, seqs {_short(body['seqs'])}, final {str(body['final']).lower()}"
    if schema == "manifest":
        items = [
            f"{c['port']} <- {c['key'].split('/', 2)[-1]} seq {c['seq']} (tick {c['tick']})" for c in body["consumed"]
        ]
        return "consumed " + "; ".join(items)
    if schema == "sensor_frame":
        parts = [
            f"vision {len(value.get('objects', []))} object(s)" if name == "vision" else f"{name} {_short(value)}"
            for name, value in body.items()
        ]
        return _cut("; ".join(parts))
    if schema == "features":
        return _cut("features " + _short(body["features"]))
    if schema == "dorsal":
        values = body["values"]
        shown = ", ".join(f"{k} {_short(values[k])}" for k in list(values)[:4])
        return _cut(f"frame_tick {body.get('frame_tick')}; {len(values)} values: {shown}, ...")
    if schema == "health":
        return _cut(", ".join(f"{k} {_short(v)}" for k, v in body.items()), 200)
    return _cut(_short(body))


def timeline(path: Path, module: str, first: int, last: int) -> str:
    """What `module` sent and what it received (its data inputs and, in lockstep, its producers'
    watermarks; in realtime the clock) with envelope ticks first..last, in the order the recorder
    received them (each publisher's own order), as a markdown table."""
    from lida.recordings.reader import read
    from lida.recordings.replay import Recording

    recording = Recording.open(path)
    mind, prefix = recording.wiring(), recording.prefix
    wired = mind[module]
    consumed = {f"{prefix}/{i.module}/{i.channel}": i.port for i in wired.inputs}
    lockstep = recording.run.get("pacing") == "lockstep"
    if lockstep:
        consumed |= {f"{prefix}/{m}/watermark": "(watermark)" for m in wired.producers}
    elif module != mind.clock:
        consumed[f"{prefix}/{mind.clock}/clock"] = "(clock)"
    own = f"{prefix}/{module}/"
    rows = [
        "| # | dir | key | tick | seq | body |",
        "|---|-----|-----|------|-----|------|",
    ]
    n = 0
    for rec in read(path):
        m = rec.message
        if not first <= m.tick <= last:
            continue
        if rec.topic.startswith(own):
            direction = "out"
        elif rec.topic in consumed:
            direction = "in"
        else:
            continue
        n += 1
        text = summary(m.schema, m.body).replace("|", "\\|")
        rows.append(f"| {n} | {direction} | `{rec.topic}` | {m.tick} | {m.seq} | {text} |")
    return "\n".join(rows) + "\n"


__all__ = ["SPECS", "Spec", "check", "generate", "main", "module_seed", "record", "timeline"]

if __name__ == "__main__":
    sys.exit(main())
