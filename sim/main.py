"""sim: the MuJoCo world as a process of the mind; it owns simulated time."""

from services.runtime.service import run

from .core import SimCore


def main() -> None:
    run("sim", SimCore)


if __name__ == "__main__":
    main()
