"""One example trial of an experiment as a small GIF (`<out>/trial.gif`), drawn by `lida render`'s code.

Kept cheap (about 30 frames, 256x192, the plain drawing, which needs no GL) so the experiments'
quick runs stay fast; a failure to draw is reported and never fails the experiment.
"""

from __future__ import annotations

from pathlib import Path

from lida.recordings.render import trial_gif, trial_span

from .runner import Run

TRIAL_GIF = "trial.gif"


def example_trial(runs: list[Run], out: Path, trial: int = 0) -> Path | None:
    """Trial ``trial`` of the first of ``runs`` (in its ground truth's numbering) drawn to ``out/trial.gif``."""
    if not runs:
        return None
    recording = runs[0].recording
    try:
        span = trial_span(recording, trial)
    except Exception as exc:  # an unreadable recording: the figures will say so
        print(f"(no {TRIAL_GIF}: {exc})", flush=True)
        return None
    done = trial_gif(recording, out / TRIAL_GIF, span)
    if done is None:
        return None
    print(f"example trial: {done.out} ({done.frames} frames, {done.renderer})", flush=True)
    return done.out
