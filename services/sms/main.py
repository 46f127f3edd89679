"""sms: the Sensory Motor System as a process: selected behavior in, motor commands out."""

from services.runtime.service import run

from .core import SmsCore


def main() -> None:
    run("sms", SmsCore)


if __name__ == "__main__":
    main()
