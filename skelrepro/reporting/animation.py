"""Motion as motion: ground truth and predictions of one window, played side by side.

Each panel is one skeleton, front view, bones coloured by SkelNet's five body parts; the
observed frames play first in grey, then the predicted frames in colour, the same frame in
every panel. Notebooks show the result inline as matplotlib's HTML/JavaScript player (no
ffmpeg); the runner saves GIFs with Pillow.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FuncAnimation, PillowWriter

from skelrepro.eval.kinematics import SKELETONS, forward_kinematics
from skelrepro.reporting.plots import PART_COLORS, joint_parts
from skelrepro.reporting.provenance import display_path

OBSERVED_COLOUR = "#9a9a9a"


def animate_window(observed: np.ndarray, target: np.ndarray, predictions: dict[str, np.ndarray],
                   dataset: str, context: int = 10, fps: int = 5, size: float = 2.2,
                   title: str = "") -> FuncAnimation:
    """``observed`` (S, C), ``target`` (T, C) and each prediction (T, C): raw exp-map frames
    of one window. Plays the last ``context`` observed frames (grey), then the T future
    frames: ground truth and each prediction in a panel of its own."""
    skeleton = SKELETONS[dataset]
    owner = joint_parts(dataset)
    seen = forward_kinematics(observed[-context:], skeleton)
    panels = {"ground truth": target, **predictions}
    futures = {name: forward_kinematics(frames, skeleton) for name, frames in panels.items()}
    if any(len(f) != len(target) for f in futures.values()):
        raise ValueError(f"every prediction must have the ground truth's {len(target)} frames")
    everything = np.concatenate([seen, *futures.values()])
    lo, hi = everything.min(axis=(0, 1)), everything.max(axis=(0, 1))
    fig, axes = plt.subplots(1, len(panels), figsize=(size * len(panels), size * 1.3), squeeze=False,
                             dpi=60)  # the player embeds every frame: small frames, small notebooks
    bones = list(skeleton.bones())
    lines = []
    for ax, name in zip(axes[0], panels):
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.axis("off")
        ax.set_title(name, fontsize=8)
        lines.append([ax.plot([], [], lw=2, solid_capstyle="round")[0] for _ in bones])
    clock = fig.text(0.5, 0.02, "", ha="center", fontsize=7)
    fig.subplots_adjust(top=0.78 if title else 0.88, bottom=0.08, wspace=0.05)
    if title:
        fig.suptitle(title, fontsize=9, y=0.98)
    n_seen = len(seen)

    def draw(frame: int):
        observing = frame < n_seen
        for panel, (name, future) in zip(lines, futures.items()):
            pose = seen[frame] if observing else future[frame - n_seen]
            for line, (p, j) in zip(panel, bones):
                line.set_data(pose[[p, j], 0], pose[[p, j], 1])
                line.set_color(OBSERVED_COLOUR if observing else PART_COLORS[owner[j]])
        ms = (frame - n_seen + 1) * 40
        clock.set_text(f"observed, {(n_seen - frame - 1) * 40} ms before the last seen frame"
                       if observing else f"predicted, +{ms} ms")
        return [line for panel in lines for line in panel] + [clock]

    anim = FuncAnimation(fig, draw, frames=n_seen + len(target), interval=1000 / fps, blit=False)
    plt.close(fig)  # shown through the player, not as a still
    return anim


GIF_WIDTH = 640  # pixels at least: what reads on a projector


def save_gif(anim: FuncAnimation, out_dir: str | Path, name: str, fps: int = 5) -> Path:
    """``figures/<name>.gif`` under ``out_dir`` (Pillow; no ffmpeg), at least GIF_WIDTH
    pixels wide (the inline player keeps its small frames)."""
    path = Path(out_dir) / "figures" / f"{name}.gif"
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.gif")
    anim.save(tmp, writer=PillowWriter(fps=fps), dpi=max(60, GIF_WIDTH / anim._fig.get_figwidth()))
    tmp.replace(path)
    return Path(display_path(path.resolve()))


def window_of(evals: dict, labels: tuple[str, ...], names: dict[str, str], t_out: int) -> dict:
    """The first test window on which every one of ``labels`` was scored at ``t_out``, from
    evaluations keyed (label, dataset, action, t_out), as :func:`animate_window`'s arguments
    (each prediction under its display name, ``names.get(label, label)``)."""
    for (label, dataset, action, t), ev in evals.items():
        if t == t_out and all((other, dataset, action, t) in evals for other in labels):
            return dict(observed=ev.observed[0], target=ev.target[0], dataset=dataset,
                        predictions={names.get(other, other): evals[(other, dataset, action, t)].pred[0]
                                     for other in labels},
                        title=f"{dataset} / {action}, srnn8 window 0")
    raise ValueError(f"no window was scored for all of {', '.join(labels)} at T = {t_out}")
