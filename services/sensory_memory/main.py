"""sensory_memory: LIDA's Sensory Memory as a process: feature detectors on sensor frames, and the dorsal stream."""

from services.runtime.service import run

from .core import SensoryMemoryCore


def main() -> None:
    run("sensory_memory", SensoryMemoryCore)


if __name__ == "__main__":
    main()
