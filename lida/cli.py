"""`lida`: the command line of the mind; every command is a row of `COMMANDS`, which `--help` and the README's
list of tools are made from."""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from services.runtime.paths import ROOT
from services.runtime.settings import Settings

if TYPE_CHECKING:  # imported where used: the command line starts fast
    from .experiments.cluster import Scheduling


def _run(args: argparse.Namespace) -> int:
    from services.runtime.settings import SettingsError, from_env

    from .check import check, procfile_names, taken_ports

    os.chdir(ROOT)
    try:
        settings = from_env()
    except SettingsError as exc:
        print(f"lida run: {exc}", file=sys.stderr)
        return 2
    procfile = Path(args.procfile).resolve() if args.procfile else ROOT / "Procfile"
    problems = check(settings.scenario, procfile, settings.mind_path())
    if not problems:
        names = procfile_names(procfile.read_text())
        unknown = [p for p in args.processes if p not in names]
        problems = [f"{procfile}: no process {p!r}" for p in unknown]
        taken = taken_ports(settings, args.processes or names)
        if taken:
            problems += taken
            problems.append(
                f"another mind (or program) holds the mesh's ports from LIDA_ZENOH_PORT={settings.zenoh_port}: "
                "give this one its own with LIDA_ZENOH_PORT=<another base> or a ZENOH_CONFIG"
            )
    if problems:
        print("lida run: the mind would not start:\n  " + "\n  ".join(problems), file=sys.stderr)
        return 2
    honcho = Path(sys.executable).with_name("honcho")
    ticks = f"{settings.ticks} ticks" if settings.ticks else "until Ctrl-C"
    print(
        f"lida run: {settings.scenario} scenario, {settings.pacing} pacing, {ticks}, "
        f"recording to {settings.recording_path()}" + (f", processes from {procfile}" if args.procfile else ""),
        file=sys.stderr,
    )
    # The environment goes to honcho as it is: every process applies the same defaults (settings.py).
    # The processes start in the checkout's root (the cwd), whichever folder the Procfile is in.
    # honcho runs as a child so that the run's summary can follow it. Ctrl-C reaches the whole
    # foreground group: honcho stops the set, lida waits for it (a Python handler, not SIG_IGN, which
    # honcho would inherit); a SIGTERM sent to lida alone is passed on to honcho.
    import signal
    import subprocess

    child: list[subprocess.Popen] = []
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGINT, signal.SIGTERM)}
    signal.signal(signal.SIGINT, lambda *_: None)
    signal.signal(signal.SIGTERM, lambda *_: [p.send_signal(signal.SIGTERM) for p in child if p.poll() is None])
    try:
        child.append(subprocess.Popen([str(honcho), "start", "-f", str(procfile), *args.processes]))
        code = child[0].wait()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    sys.stdout.flush()
    recording = settings.recording_path()
    if recording.is_file():
        from .recordings.summary import facts, format_outcome

        print("\n" + format_outcome(facts(recording)), flush=True)
    else:
        print(f"lida run: no recording at {recording}", file=sys.stderr)
    return code if code >= 0 else 128 - code


def _check(args: argparse.Namespace) -> int:
    from .check import check

    problems = check(args.scenario)
    for problem in problems:
        print(problem, file=sys.stderr)
    if not problems:
        print("ok: schemas, mind.toml, the Procfile and the declaration fit together")
    return 1 if problems else 0


def _inspect(args: argparse.Namespace) -> int:
    from lida.recordings.inspect import format_channels, summary

    print(format_channels(summary(Path(args.file))))
    return 0


def _replay(args: argparse.Namespace) -> int:
    from lida.recordings.replay import Recording, replay

    modules = args.module or Recording.open(Path(args.file)).wiring().names
    failed = 0
    for module in modules:
        result = replay(Path(args.file), module)
        print(result.report())
        failed += not result.ok
    return 1 if failed else 0


def _positive(text: str) -> int:
    """An argparse type: a whole number of 1 or more."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of 1 or more, got {text!r}")
    return value


def _rate(text: str) -> float:
    """An argparse type: a rate above 0 (simulated seconds per wall second)."""
    try:
        value = float(text)
    except ValueError:
        value = 0.0
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a number above 0, got {text!r}")
    return value


def _experiment(args: argparse.Namespace) -> int:
    from .experiments import cluster, grip, lift, priming, progress, push, runner

    progress.QUIET = args.quiet

    def stop(signum: int, _frame: object) -> None:
        """Ctrl-C or SIGTERM: the minds it started stop with it (each runs in a process group of its own)."""
        runner.stop_minds()
        raise SystemExit(128 + signum)

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, stop)

    out = Path(args.out or f"out/{args.name}{'-quick' if args.quick else ''}")
    if args.name != "lift" and (args.blocks is not None or args.repetitions is not None or args.unit is not None):
        raise SystemExit("lida experiment: --blocks, --repetitions and --unit are the lift experiment's")
    if args.name not in ("lift", "push") and args.jobs != 1:
        raise SystemExit("lida experiment: --jobs is the lift and push experiments'")
    cluster.SCHEDULING = _scheduling(args)
    if args.name != "push" and (args.seeds is not None or args.layout):
        raise SystemExit("lida experiment: --seeds and --layout are the push experiment's")
    given = [
        f"--{k.replace('_', '-')}"
        for k in ("trials", "control_trials", "rate", "pacing", "no_ablations")
        if getattr(args, k)
    ]
    if args.name != "priming" and given:
        raise SystemExit(f"lida experiment: {', '.join(given)} belong to the priming experiment")
    if args.name == "priming":
        pacings = None if args.pacing in (None, "both") else (args.pacing,)
        return priming.main(
            out,
            args.quick,
            args.seed,
            args.port,
            args.replot,
            args.trials,
            args.control_trials,
            args.rate,
            pacings,
            not args.no_ablations,
            args.fresh,
        )
    if args.name == "lift":
        return lift.main(
            out,
            args.quick,
            args.seed,
            args.port,
            args.replot,
            args.blocks,
            args.repetitions,
            args.jobs,
            args.unit or lift.UNIT,
            args.fresh,
        )
    if args.name == "push":
        return push.main(
            out, args.quick, args.seed, args.port, args.replot, args.seeds, args.jobs, args.layout, args.fresh
        )
    return grip.main(out, args.quick, args.seed, args.port, args.replot, args.fresh)


def _scheduling(args: argparse.Namespace) -> Scheduling:
    """Where `lida experiment` runs its conditions (lida.experiments.cluster.Scheduling), its options checked."""
    from .experiments.cluster import Scheduling

    if args.cluster is not None and args.jobs != 1:
        raise SystemExit("lida experiment: --jobs sizes the LocalCluster here; --cluster's scheduler has its workers")
    if args.store is not None and args.cluster is None:
        raise SystemExit("lida experiment: --store is for --cluster (here the runs go into --out)")
    if args.resume and args.fresh:
        raise SystemExit("lida experiment: --resume and --fresh say opposite things; give one")
    return Scheduling(args.cluster, Path(args.store) if args.store else None)


def _params(args: argparse.Namespace) -> int:
    from .protocol.params import render, render_markdown, write_markdown

    if args.write:
        changed = write_markdown(args.write)
        print(f"{args.write}: {'the parameter tables written' if changed else 'its parameter tables are current'}")
    elif args.markdown:
        print(render_markdown(), end="")
    else:
        print(render(args.module))
    return 0


def _timing(args: argparse.Namespace) -> int:
    from lida.recordings.timing import cycle_timing

    timing = cycle_timing(Path(args.file), args.stimulus)
    print(timing.report())
    return 0 if timing.behavior is not None else 1


def _export(args: argparse.Namespace) -> int:
    from lida.recordings.export import to_csv, to_json_mcap

    if args.json:
        to_json_mcap(Path(args.file), Path(args.json))
        print(f"wrote {args.json}")
    if args.csv:
        to_csv(Path(args.file), Path(args.csv))
        print(f"wrote {args.csv}/")
    if args.foxglove:
        from lida.recordings.foxglove import to_foxglove

        to_foxglove(Path(args.file), Path(args.foxglove), runtime=args.all)
        print(f"wrote {args.foxglove}")
    if not (args.json or args.csv or args.foxglove):
        print("lida export: say --json OUT.mcap, --csv FOLDER and/or --foxglove OUT.mcap", file=sys.stderr)
        return 2
    return 0


def _recover(args: argparse.Namespace) -> int:
    from lida.recordings.export import recover

    recover(Path(args.file), Path(args.out))
    print(f"wrote {args.out}")
    return 0


def _certs(args: argparse.Namespace) -> int:
    from services.runtime.wiring import WiringError, wiring

    from .deploy.certs import make

    try:
        mind = wiring(Path(args.mind)) if args.mind else wiring()
    except WiringError as exc:
        print(f"lida certs: {exc}", file=sys.stderr)
        return 2
    folder = Path(args.dir)
    stems = make(folder, mind, args.address, args.days)
    print(
        f"wrote {', '.join(stems)} (.pem, .key) and access_control.json5 to {folder}; "
        f"the routers' certificate names localhost, 127.0.0.1{''.join(', ' + a for a in args.address)}"
    )
    return 0


def _conformance(args: argparse.Namespace) -> int:
    from .protocol.conformance import main as conformance

    command = getattr(args, "candidate", None)
    if not command:
        raise SystemExit(
            "lida conformance: put the candidate's command after --, e.g. "
            "lida conformance sensory_memory -- bin/native sensory_memory"
        )
    if args.command_line:  # what came between MODULE and --: lida's options, or a command missing its --
        raise SystemExit(
            f"lida conformance: unexpected {' '.join(args.command_line)!r} before --; options go "
            "before MODULE or after it, the candidate's command after --"
        )
    pacings = ["lockstep", "realtime"] if args.pacing == "both" else [args.pacing]
    recording = Path(args.recording) if args.recording else None
    secure = Path(args.secure) if args.secure else None
    return conformance(
        args.module, command, recording, pacings, args.ticks, args.scenario, args.seed, Path(args.out), secure=secure
    )


def _bench(args: argparse.Namespace) -> int:
    from .bench.speed import main as bench

    return bench(args)


@dataclass(frozen=True)
class Command:
    """One command of `lida`: its one-line help (`lida --help`) and the examples the README's tool list shows."""

    help: str
    examples: tuple[tuple[str, str], ...]  # (what follows `.venv/bin/lida `, what it does)
    own_parser: str = ""  # a module whose main(argv) parses the command's own arguments


#: Every command, in the order `lida --help` and the README list them (`commands_text`).
COMMANDS: dict[str, Command] = {
    "run": Command("start the whole mind with honcho (settings from the environment)", ()),
    "check": Command(
        "check schemas, mind.toml, the Procfile and a scenario before launch",
        (("check", "schemas, mind.toml, Procfile and the declaration fit together"),),
    ),
    "params": Command(
        "every module's parameters: key, default, meaning",
        (("params [MODULE]", "every parameter: key, default, meaning"),),
    ),
    "timing": Command(
        "the cognitive cycle's timing for a stimulus, from a recording",
        (("timing FILE.mcap", "the cognitive cycle's timing for a stimulus"),),
    ),
    "inspect": Command(
        "summarise a recording: channels, counts, gaps, ticks",
        (("inspect FILE.mcap", "channels, counts, sequence gaps, ticks"),),
    ),
    "summary": Command(
        "what a run did, from its recording: behaviors, broadcasts, plans, the outcome",
        (("summary FILE.mcap", "what the run did: behaviors, broadcasts, plans, the outcome"),),
        own_parser="lida.recordings.summary",
    ),
    "top": Command(
        "a live view of a running mind in the terminal (read only)",
        (("top", "a live view of a running mind (read only)"),),
        own_parser="lida.live.top",
    ),
    "render": Command(
        "draw a recorded run, the arm and the object, to an MP4 or a GIF",
        (("render FILE.mcap --out run.mp4", "the arm and the object, drawn frame by frame"),),
        own_parser="lida.recordings.render",
    ),
    "foxglove": Command(
        "stream a running mind to the Foxglove app (WebSocket)",
        (("foxglove", "stream a running mind to the Foxglove app (WebSocket)"),),
        own_parser="lida.live.bridge",
    ),
    "replay": Command(
        "replay modules of a recording and compare their outputs",
        (("replay FILE.mcap [--module sms]", "rebuild cores from the recording and compare outputs"),),
    ),
    "export": Command(
        "export a recording for the MCAP CLI / Foxglove (JSON) or as CSV",
        (
            ("export FILE.mcap --json OUT.mcap --csv FOLDER", "for the MCAP CLI, or CSV"),
            ("export FILE.mcap --foxglove OUT.mcap", "for Foxglove: 3D scene, plots, every channel"),
        ),
    ),
    "recover": Command(
        "mend a recording cut short (killed recorder) into a finished file",
        (("recover CUT.mcap MENDED.mcap", "a killed recorder's file, mended (as `mcap recover` does)"),),
    ),
    "experiment": Command("rerun a chapter's experiments on the live mind: figures and tables", ()),
    "bench": Command(
        "measure latency, lockstep speed, realtime CPU and lag, realtime reliability",
        (("bench", "latency, lockstep and in-process speed, realtime CPU and lag"),),
    ),
    "vectors": Command(
        "write or check the shared test vectors (protocol/vectors)", (), own_parser="lida.protocol.vectors"
    ),
    "conformance": Command(
        "check a program that replaces one module against a recording, over real Zenoh (PROTOCOL.md)",
        (("conformance MODULE -- COMMAND...", "does a program behave as that module? (PROTOCOL.md)"),),
    ),
    "certs": Command(
        "the secure profile's certificates: a CA, the routers', one per process of mind.toml, an observer's", ()
    ),
}


def commands_text() -> str:
    """The README's list of tools: every example of every command, from the table."""
    rows = [(f".venv/bin/lida {usage}", what) for c in COMMANDS.values() for usage, what in c.examples]
    return "\n".join(f"    {r:<40}  # {what}" for r, what in rows)


def parser() -> argparse.ArgumentParser:
    """The argument parser (kept separate so tests can check the help text)."""
    p = argparse.ArgumentParser(prog="lida", description=__doc__)
    sub = p.add_subparsers(dest="command", required=True)
    subs = {  # in the table's order, which is --help's
        name: sub.add_parser(name, help=c.help + ("; see --help" if c.own_parser else ""))
        for name, c in COMMANDS.items()
    }
    run = subs["run"]
    run.add_argument("processes", nargs="*", help="only these Procfile processes (default: all)")
    run.add_argument(
        "--procfile",
        metavar="FILE",
        help="another Procfile: the same processes, some run by other programs (e.g. Procfile.rust)",
    )
    run.set_defaults(func=_run)
    check = subs["check"]
    check.add_argument("--scenario", default=os.environ.get("LIDA_SCENARIO") or Settings().scenario)
    check.set_defaults(func=_check)
    inspect = subs["inspect"]
    inspect.add_argument("file")
    inspect.set_defaults(func=_inspect)
    replay = subs["replay"]
    replay.add_argument("file")
    replay.add_argument("--module", action="append", help="module to replay (repeatable; default: every module)")
    replay.set_defaults(func=_replay)
    experiment = subs["experiment"]
    experiment.add_argument(
        "name",
        choices=["grip", "lift", "push", "priming"],
        help="grip: chapter 4 (Fig. 12-15, robustness); lift: chapter 5 (Fig. 19, 20);"
        " push: chapter 6 (Fig. 24, Table 3); priming: chapter 7 (Table 4, Fig. 28, Table 5)",
    )
    experiment.add_argument("--quick", action="store_true", help="a reduced size (what CI runs)")
    experiment.add_argument("--out", help="output folder (default out/<name>)")
    experiment.add_argument("--seed", type=int, default=0)
    experiment.add_argument("--port", type=int, default=7600, help="first Zenoh port of the runs")
    experiment.add_argument("--replot", action="store_true", help="draw the figures again from the recordings")
    experiment.add_argument(
        "--quiet", action="store_true", help="no progress (a bar and an ETA on a terminal, a line per run otherwise)"
    )
    experiment.add_argument(
        "--fresh",
        action="store_true",
        help="run every condition again (by default a condition already run to its end in --out, declared the same, "
        "is kept: an interrupted experiment resumes)",
    )
    experiment.add_argument(
        "--resume", action="store_true", help="the default, said out loud: skip the conditions already run in --out"
    )
    experiment.add_argument("--blocks", type=_positive, help="lift: Fig. 19's blocks of 60 lifts (default 40, quick 1)")
    experiment.add_argument(
        "--repetitions", type=_positive, help="lift: Fig. 20's sequences per switching rate (default 25; --quick 2)"
    )
    experiment.add_argument("--seeds", type=_positive, help="push: agents per condition (default 10; --quick 1)")
    experiment.add_argument(
        "--layout",
        action="append",
        help="push: run this layout of the arena only (repeatable; default all: fig23, dense, central, walls, ahead; "
        "--quick fig23)",
    )
    experiment.add_argument(
        "--jobs", type=_positive, default=1, help="lift, push: minds run at once here, as Dask workers (2 suit 2 cores)"
    )
    experiment.add_argument(
        "--cluster",
        metavar="ADDRESS",
        help="send the conditions to a running Dask scheduler (tcp://host:8786) instead of a LocalCluster here",
    )
    experiment.add_argument(
        "--store",
        metavar="PATH",
        help="with --cluster: a folder the workers and this machine share; the runs stay there (default: the "
        "workers send their files back into --out)",
    )
    experiment.add_argument(
        "--unit",
        type=int,
        choices=(10, 32),
        help="lift: ticks in the chapter's time unit, the SMS's step: 10 (default) or 32 (the author's Webots step)",
    )
    experiment.add_argument(
        "--trials", type=_positive, help="priming: realtime trials per configuration (default 1000; --quick 4)"
    )
    experiment.add_argument(
        "--control-trials", type=_positive, help="priming: lockstep control trials per configuration (default 100)"
    )
    experiment.add_argument("--rate", type=_rate, help="priming: LIDA_RATE of the realtime runs (default 2; --quick 1)")
    experiment.add_argument(
        "--pacing", choices=["realtime", "lockstep", "both"], help="priming: which pacings to run (default both)"
    )
    experiment.add_argument(
        "--no-ablations",
        action="store_true",
        help="priming: leave out the ablations (no tension growth; a slower conscious path; a fixed maximal force), "
        "lockstep condition sets",
    )
    experiment.set_defaults(func=_experiment)
    params = subs["params"]
    params.add_argument("module", nargs="?", help="only this module")
    params.add_argument(
        "--markdown",
        action="store_true",
        help="every module's as Markdown tables: key, type, default, meaning (PROTOCOL.md section 8)",
    )
    params.add_argument(
        "--write",
        metavar="FILE",
        help="put those tables between FILE's markers (PROTOCOL.md: lida params --write PROTOCOL.md)",
    )
    params.set_defaults(func=_params)
    timing = subs["timing"]
    timing.add_argument("file")
    timing.add_argument("--stimulus", default="stop", help="the stimulus (and PAM node) to follow (default stop)")
    timing.set_defaults(func=_timing)
    export = subs["export"]
    export.add_argument("file")
    export.add_argument("--json", metavar="OUT.mcap")
    export.add_argument("--csv", metavar="FOLDER")
    export.add_argument("--foxglove", metavar="OUT.mcap", help="for Foxglove with no set-up: 3D scene, plots, JSON")
    export.add_argument(
        "--all", action="store_true", help="with --foxglove: the modules' manifest, watermark and health channels too"
    )
    export.set_defaults(func=_export)
    mend = subs["recover"]
    mend.add_argument("file")
    mend.add_argument("out")
    mend.set_defaults(func=_recover)
    certs = subs["certs"]
    certs.description = (
        "Write into DIR a CA (kept if DIR has one), the routers' certificate (CN lida-router), one "
        "certificate per process of mind.toml (CN = the process's name) and an observer's (CN lida-observer), "
        "and the routers' access control generated from mind.toml (access_control.json5; python -m lida.deploy.router "
        "CONFIG --mind mind.toml generates the same at start). Keys are written mode 0600."
    )
    certs.add_argument("dir", metavar="DIR", help="where to write them (deploy/secure/certs is what the profile names)")
    certs.add_argument(
        "--address",
        action="append",
        default=[],
        metavar="ADDRESS",
        help="an IP address or DNS name the routers are reached at besides localhost (repeatable)",
    )
    certs.add_argument("--mind", metavar="FILE", help="the mind's graph (default: mind.toml of this checkout)")
    certs.add_argument("--days", type=_positive, default=825, help="how long the certificates last (default 825)")
    certs.set_defaults(func=_certs)
    conformance = subs["conformance"]
    conformance.description = (
        "Start COMMAND as MODULE, stand in for the rest of the mind, play its recorded inputs in "
        "lockstep and realtime, and check its outputs, watermarks, manifests, seqs, health, liveliness and "
        "survival of bad input. Example: lida conformance sensory_memory -- bin/native sensory_memory"
    )
    conformance.add_argument("module", help="the module it replaces (a name in mind.toml)")
    conformance.add_argument(
        "command_line", nargs="*", metavar="-- COMMAND...", help="the candidate's command line, after --"
    )
    conformance.add_argument("--recording", help="a lockstep recording of the whole mind (default: made once, here)")
    conformance.add_argument("--pacing", choices=["lockstep", "realtime", "both"], default="both")
    conformance.add_argument(
        "--scenario",
        default="all",
        help="the reference run's scenario: a name, a .toml, or all (default: every shipped "
        "one, grip, lift, push and priming, each its own reference)",
    )
    conformance.add_argument("--ticks", type=_positive, default=1500, help="the reference run's ticks (default 1500)")
    conformance.add_argument("--seed", type=int, default=0)
    conformance.add_argument("--out", default="out/conformance", help="reference and logs (default out/conformance)")
    conformance.add_argument(
        "--secure",
        metavar="DIR",
        help="run the candidate in the secure profile (TLS, its own certificate, a router with "
        "access control): certificates from DIR, made there by lida certs if it has none",
    )
    conformance.set_defaults(func=_conformance)
    bench = subs["bench"]
    bench.add_argument("--ticks", type=int, default=5000, help="lockstep ticks of the grip scenario (default 5000)")
    bench.add_argument("--messages", type=int, default=2000, help="messages for the latency test (default 2000)")
    bench.add_argument("--realtime-s", type=float, default=10.0, help="simulated seconds of each realtime run")
    bench.add_argument(
        "--repeat",
        type=_positive,
        default=3,
        help="runs of each measure the targets are taken from, as their median (default 3)",
    )
    bench.add_argument(
        "--priming-rate",
        type=float,
        default=4.0,
        help="LIDA_RATE of the realtime priming run whose largest lag is reported (default 4)",
    )
    bench.add_argument(
        "--reliability",
        type=int,
        default=0,
        metavar="N",
        help="instead: N realtime grips (seeds 1..N) and how many lift",
    )
    bench.add_argument("--reliability-ticks", type=int, default=4000, help="ticks of each reliability run")
    bench.add_argument(
        "--recordings",
        type=int,
        default=0,
        metavar="N",
        help="instead: N runs of `lida run` in each pacing beside a CPU-bound process, and how many "
        "recordings are finished, recovered or lost",
    )
    bench.add_argument("--recordings-ticks", type=int, default=4000, help="ticks of each --recordings run")
    bench.add_argument(
        "--flood",
        type=float,
        default=0.0,
        metavar="RATE",
        help="instead: the realtime mind in the secure profile, without and with a peer holding "
        "perception's certificate putting RATE messages a second on perception's step key",
    )
    bench.add_argument("--flood-ticks", type=int, default=10000, help="ticks of each --flood run")
    bench.add_argument("--hog", action="store_true", help="with --reliability: again beside a CPU-bound process")
    bench.add_argument("--json", metavar="FILE", help="also write the figures as JSON")
    bench.add_argument(
        "--no-native",
        action="store_true",
        help="leave out the Rust sensory memory's runs (Procfile.rust; they need cargo)",
    )
    bench.set_defaults(func=_bench)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of the `lida` console script."""
    argv = sys.argv[1:] if argv is None else argv
    own = COMMANDS[argv[0]].own_parser if argv[:1] and argv[0] in COMMANDS else ""
    if own:  # their own options, which argparse would take for lida's
        module = importlib.import_module(own)
        return module.main(argv[1:])
    candidate: list[str] | None = None
    if argv[:1] == ["conformance"] and "--" in argv:  # the candidate's command is its own: argparse never sees it
        split = argv.index("--")
        argv, candidate = argv[:split], argv[split + 1 :]
    args = parser().parse_args(argv)
    args.candidate = candidate
    try:
        return args.func(args)
    except (FileNotFoundError, ValueError) as exc:
        print(f"lida {args.command}: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
