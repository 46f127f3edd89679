"""The small runtime every module shares: envelope, schemas, settings, wiring, lockstep, shell.

Importing this package (what a core does) brings no transport: the shell and Zenoh live in
`services.runtime.shell` and `services.runtime.service`, which only a process's entry point imports.
"""

from .core import Core, Inputs, ModuleParams, Outputs
from .envelope import DecodeError, Message, decode, encode
from .settings import Settings, SettingsError, from_env

__all__ = [
    "Core",
    "DecodeError",
    "Inputs",
    "Message",
    "ModuleParams",
    "Outputs",
    "Settings",
    "SettingsError",
    "decode",
    "encode",
    "from_env",
]
