"""perception: LIDA's Perceptual Associative Memory as a process: features in, percepts out."""

from services.runtime.service import run

from .core import PerceptionCore


def main() -> None:
    run("perception", PerceptionCore)


if __name__ == "__main__":
    main()
