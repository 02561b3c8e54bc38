"""Contact sheets: a few poses per label, drawn from the built data, to check the retargeting by eye.

One PNG per source. Each row is one label (the first clip of it, not mirrored): four poses seen
from the front (+Z, the direction the clip starts facing), the subject's left side in blue and right
in red, and the root trajectory from above. The subject faces you, so their left (blue) is on your
right. A wrong joint map shows at once: crossed legs, arms in the wrong place, red on your right.
"""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from tricmotion.skeleton import JOINT_NAMES, PARENTS

LEFT, RIGHT, CENTRE = "#2f6fd0", "#d03a2f", "#333333"
VIEW_NOTE = "poses face the viewer (+Z at the start); subject's left = blue (on your right), right = red"


def _bone_colours() -> list[str]:
    out = []
    for j in range(1, len(JOINT_NAMES)):
        name = JOINT_NAMES[j]
        out.append(LEFT if name.startswith("l_") else RIGHT if name.startswith("r_") else CENTRE)
    return out


def pick_rows(labels: dict, max_rows: int) -> dict[str, list[str]]:
    """source -> clip ids, one per label (content, or group when there is no content)."""
    chosen: dict[str, dict[str, str]] = defaultdict(dict)
    for cid in sorted(labels):
        lab = labels[cid]
        if lab.get("mirror"):
            continue
        key = lab.get("content") or lab.get("group")
        chosen[lab["source"]].setdefault(key, cid)
    return {src: [rows[k] for k in sorted(rows)][:max_rows] for src, rows in chosen.items()}


def draw_motion_row(ax, traj, joints: np.ndarray, title: str, poses: int = 4, fps: int = 20) -> None:
    """One row: `poses` poses of joints (T, 22, 3) seen from +Z on `ax`, the root path from above on `traj`."""
    from matplotlib.collections import LineCollection

    colours = _bone_colours()
    frames = np.linspace(0, len(joints) - 1, poses).round().astype(int)
    for k, t in enumerate(frames):
        p = joints[t] - joints[t, 0] * np.array([1, 0, 1])  # centre each pose on its root
        p[:, 0] += 1.0 * k
        segs = np.stack([p[1:, :2], p[PARENTS[1:], :2]], axis=1)
        ax.add_collection(LineCollection(segs, colors=colours, linewidths=1.6))
        ax.text(1.0 * k, -0.12, f"{t / fps:.1f}s", ha="center", fontsize=6, color="#666")
    ax.set_xlim(-0.6, poses - 0.4)
    ax.set_ylim(-0.2, 2.0)
    ax.set_aspect("equal")
    ax.axhline(0, color="#bbb", lw=0.5)
    ax.set_xticks([]), ax.set_yticks([])
    ax.set_title(title, fontsize=6, loc="left")
    traj.plot(joints[:, 0, 0], joints[:, 0, 2], color="#444", lw=1)
    traj.plot(joints[0, 0, 0], joints[0, 0, 2], "o", color="#2a2", ms=3)
    centre = (joints[:, 0, [0, 2]].max(0) + joints[:, 0, [0, 2]].min(0)) / 2
    half = max(np.ptp(joints[:, 0, [0, 2]], axis=0).max() / 2 * 1.1, 0.5)  # at least 1 m across
    traj.set_xlim(centre[0] - half, centre[0] + half)
    traj.set_ylim(centre[1] - half, centre[1] + half)
    traj.set_aspect("equal")
    traj.set_xticks([]), traj.set_yticks([])
    traj.set_title(f"root from above, {2 * half:.1f} m across", fontsize=6)


def draw_sheet(rows: list[tuple[np.ndarray, str]], title: str, path: Path, poses: int = 4) -> Path:
    """A PNG of rows (joints (T, 22, 3), row title), one `draw_motion_row` each."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), 2, figsize=(7, 2.0 * len(rows) + 0.6),
                             gridspec_kw={"width_ratios": [3, 1]}, squeeze=False)
    for row, (joints, row_title) in enumerate(rows):
        draw_motion_row(axes[row, 0], axes[row, 1], joints, row_title, poses)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.5 / fig.get_figheight()))
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def draw_contact_sheets(root: Path, out_dir: Path | None = None, poses: int = 4, max_rows: int = 30) -> list[Path]:
    root = Path(root)
    out_dir = Path(out_dir) if out_dir else root
    labels = json.loads((root / "labels.json").read_text())
    written = []
    for source, ids in sorted(pick_rows(labels, max_rows).items()):
        rows = []
        for cid in ids:
            lab = labels[cid]
            name = lab.get("content") or lab.get("group")
            style = f" / {lab['style']}" if lab.get("style") else ""
            caption = (root / "texts" / f"{cid}.txt").read_text().split("#", 1)[0]
            rows.append((np.load(root / "new_joints" / f"{cid}.npy"), f"{name}{style}  [{cid}]  \"{caption}\""))
        written.append(draw_sheet(rows, f"{source}: {VIEW_NOTE}", out_dir / f"contact_sheet_{source}.png", poses))
    return written
