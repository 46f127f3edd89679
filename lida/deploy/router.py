"""A Zenoh router for one host of a mind deployed over several machines.

    .venv/bin/python -m lida.deploy.router deploy/sim-host.json5
    .venv/bin/python -m lida.deploy.router deploy/secure/router.json5 --mind mind.toml

Opens a session in router mode from the json5 file named (its `mode` is set to "router"
whatever the file says) and keeps it until SIGTERM or SIGINT, then exits 0. Every process
on the host is a client of this router (deploy/client.json5), and the routers of the hosts
connect to each other, so data, subscriptions and liveliness tokens cross between hosts.
A file that is not a valid config, or endpoints that cannot be listened on, stop it with
exit code 2 and a message naming the file. With `--mind`, its `access_control` is the one
generated from that mind.toml (`lida.deploy.certs.access_control`: default deny, each process's
certificate allowed only its own keys and what it consumes), whatever the file says.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import zenoh

from services.runtime.stopping import StopFlag

USAGE = "usage: python -m lida.deploy.router CONFIG.json5 [--mind mind.toml]"


def _fail(message: str) -> int:
    print(f"lida.deploy.router: {message}", file=sys.stderr, flush=True)
    return 2


def load(path: str) -> zenoh.Config:
    """The router config from `path` (mode forced to router); ValueError naming the file if bad."""
    if not Path(path).is_file():
        raise ValueError(f"{path}: no such config file")
    try:
        conf = zenoh.Config.from_file(path)
        conf.insert_json5("mode", '"router"')
    except (zenoh.ZError, ValueError) as exc:
        raise ValueError(f"{path}: not a valid Zenoh config: {exc}") from None
    return conf


def guard(conf: zenoh.Config, mind_path: str) -> None:
    """Put the access control generated from `mind_path` in `conf`; ValueError naming the file if it is bad."""
    from services.runtime import wiring  # noqa: PLC0415 - only with --mind

    from .certs import access_control  # noqa: PLC0415 - cryptography is needed only with --mind

    try:
        mind = wiring.load(Path(mind_path))
    except (wiring.WiringError, OSError) as exc:
        raise ValueError(f"--mind {mind_path}: {exc}") from None
    conf.insert_json5("access_control", json.dumps(access_control(mind)))
    print(f"lida.deploy.router: access control from {mind_path}: {len(mind.processes)} processes, an observer and the "
          "routers, each by its certificate's common name; default deny", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Run the router until SIGTERM or SIGINT; 0 on a clean stop, 2 on a bad config or a taken port."""
    args = sys.argv[1:] if argv is None else argv
    mind_path = None
    if len(args) == 3 and args[1] == "--mind":
        args, mind_path = args[:1], args[2]
    if len(args) != 1 or args[0].startswith("-"):
        return _fail(USAGE)
    path = args[0]
    try:
        conf = load(path)
        if mind_path is not None:
            guard(conf, mind_path)
    except ValueError as exc:
        return _fail(str(exc))
    stop = StopFlag().install()
    zenoh.try_init_log_from_env()
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as exc:
        if "Address already in use" in str(exc):
            return _fail(f"{path}: cannot listen on its endpoints: the address is in use (another router here?)")
        return _fail(f"{path}: cannot open the router: {exc}")
    print(f"lida.deploy.router: routing with {path} (zid {session.info.zid()})", file=sys.stderr, flush=True)
    try:
        while not stop.wait(1.0):
            pass
    finally:
        session.close()
    print("lida.deploy.router: stopped", file=sys.stderr, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
