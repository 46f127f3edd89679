"""procedural: LIDA's Procedural Memory and Action Selection as a process: broadcasts in, behaviors out."""

from services.runtime.service import run

from .core import ProceduralCore


def main() -> None:
    run("procedural", ProceduralCore)


if __name__ == "__main__":
    main()
