"""workspace: LIDA's Workspace as a process: the Current Situational Model and its structure-building codelets."""

from services.runtime.service import run

from .core import WorkspaceCore


def main() -> None:
    run("workspace", WorkspaceCore)


if __name__ == "__main__":
    main()
