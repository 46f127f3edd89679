"""Where a scenario's values come from, as its own comments say.

Every line of a scenario that gives a number names its source in its comment: "# seed N" (a line of
the dissertation), "# agent: ..." (Dong's public agent: a config key or a class), or "# chosen ..."
(ours, with why). A line with none of them is "unsaid". The experiments print the counts, so a value
that came from nowhere shows.
"""

from __future__ import annotations

import re
from pathlib import Path

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
KINDS = ("seed", "agent", "chosen", "unsaid")


def provenance(path: Path) -> dict[str, int]:
    """How many of the file's number-giving lines come from the dissertation, the agent, or are chosen.

    A line that gives several numbers counts once; the values of a scenario it extends are its own file's.
    """
    counts = dict.fromkeys(KINDS, 0)
    for line in path.read_text().splitlines():
        code, _, comment = line.partition("#")
        value = re.sub(r'"[^"]*"', "", code.split("=", 1)[1]) if "=" in code else ""  # numbers, not names
        if not any(ch.isdigit() for ch in value):
            continue
        tag = comment.strip().split(":")[0].split(" ")[0].lower()
        counts[tag if tag in counts else "unsaid"] += 1
    return counts


def line(name: str, counts: dict[str, int]) -> str:
    """The counts as the summaries print them."""
    return (f"values of scenarios/{name}.toml: {counts['seed']} from the dissertation, {counts['agent']} from Dong's "
            f"agent, {counts['chosen']} chosen, {counts['unsaid']} unsaid (each line's comment names its source)")
