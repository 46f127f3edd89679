"""global_workspace: LIDA's Global Workspace as a process: attention codelets, coalitions, the broadcast."""

from services.runtime.service import run

from .core import GlobalWorkspaceCore


def main() -> None:
    run("global_workspace", GlobalWorkspaceCore)


if __name__ == "__main__":
    main()
