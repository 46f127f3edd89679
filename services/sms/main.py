"""sms: the Sensory Motor System as a process: selected behavior in, motor commands out."""

from services.runtime.service import run

from .core import SmsCore
from .estimation import preload


def main() -> None:
    preload()
    run("sms", SmsCore)


if __name__ == "__main__":
    main()
