"""BVH (Biovision hierarchy) reader: skeleton, motion table, forward kinematics on all frames at once.

Conventions (checked on the Bandai and CMU files):
- Rotation channels compose in the order listed: `Zrotation Xrotation Yrotation` is Rz @ Rx @ Ry.
- Position channels, where a joint has them, replace its OFFSET (Bandai gives every joint position
  channels equal to its offset, and the root's Yposition is the hip height: adding would double it).
- An `End Site` becomes a node named `<parent>.end` with no channels (CMU's toe tips are end sites).
Positions come out in the file's units (both BVH sources here use centimetres).
"""
import re
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tricmotion.data.kinematics import euler_matrices, forward_kinematics, with_ancestors

_POSITION = {"Xposition": 0, "Yposition": 1, "Zposition": 2}
_ROTATION = {"Xrotation": "X", "Yrotation": "Y", "Zrotation": "Z"}
_MOTION = re.compile(r"^[ \t]*MOTION[ \t\r]*$", re.MULTILINE)


@dataclass(frozen=True)
class BvhSkeleton:
    names: tuple[str, ...]                 # (J,) joints in file order, end sites as "<parent>.end"
    parents: tuple[int, ...]               # (J,) index of each parent, -1 for the root
    offsets: np.ndarray                    # (J, 3) OFFSET of each node, file units
    channels: tuple[tuple[str, ...], ...]  # (J,) channel names of each node, as listed
    first_column: tuple[int, ...]          # (J,) column of each node's first channel in the motion

    @property
    def num_channels(self) -> int:
        return sum(len(c) for c in self.channels)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"BVH skeleton has no joint {name!r}") from None


@dataclass(frozen=True)
class Bvh:
    skeleton: BvhSkeleton
    motion: np.ndarray   # (F, C) channel values per frame, degrees and file units
    frame_time: float    # seconds

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def num_frames(self) -> int:
        return self.motion.shape[0]


def _parse_hierarchy(tokens: list[str]) -> BvhSkeleton:
    names, parents, offsets, channels, first = [], [], [], [], []
    stack: list[int] = []
    column = 0
    pos = 0

    def take(count: int) -> list[str]:
        nonlocal pos
        if pos + count > len(tokens):
            raise ValueError("BVH hierarchy ends early (truncated file?)")
        out = tokens[pos:pos + count]
        pos += count
        return out

    def floats(values: list[str], what: str) -> list[float]:
        try:
            return [float(v) for v in values]
        except ValueError:
            raise ValueError(f"BVH {what}: expected numbers, got {' '.join(values)!r}") from None

    if take(1) != ["HIERARCHY"]:
        raise ValueError("not a BVH file: it does not start with HIERARCHY")
    while pos < len(tokens):
        word = take(1)[0]
        if word in ("ROOT", "JOINT"):
            if (word == "ROOT") != (not stack):
                raise ValueError(f"BVH hierarchy: {word} at the wrong depth")
            if word == "ROOT" and names:
                raise ValueError("BVH hierarchy: more than one ROOT")
            name = take(1)[0]
        elif word == "End":
            if take(1) != ["Site"] or not stack:
                raise ValueError("BVH hierarchy: malformed End Site")
            name = names[stack[-1]] + ".end"
        elif word == "}":
            if not stack:
                raise ValueError("BVH hierarchy: unbalanced braces")
            stack.pop()
            if not stack:
                break
            continue
        else:
            raise ValueError(f"BVH hierarchy: unexpected token {word!r}")
        if take(1) != ["{"] or take(1) != ["OFFSET"]:
            raise ValueError(f"BVH hierarchy: joint {name!r} lacks '{{ OFFSET'")
        offset = floats(take(3), f"OFFSET of {name}")
        node_channels: tuple[str, ...] = ()
        if word != "End" and pos < len(tokens) and tokens[pos] == "CHANNELS":
            take(1)
            count = take(1)[0]
            if not count.isdigit():
                raise ValueError(f"BVH hierarchy: bad channel count {count!r} for {name!r}")
            node_channels = tuple(take(int(count)))
            unknown = [c for c in node_channels if c not in _POSITION and c not in _ROTATION]
            if unknown:
                raise ValueError(f"BVH hierarchy: unknown channels {unknown} for {name!r}")
        names.append(name)
        parents.append(stack[-1] if stack else -1)
        offsets.append(offset)
        channels.append(node_channels)
        first.append(column)
        column += len(node_channels)
        stack.append(len(names) - 1)
    if stack or not names:
        raise ValueError("BVH hierarchy ends early (truncated file?)")
    if len(set(names)) != len(names):
        raise ValueError("BVH hierarchy: duplicate joint names")
    return BvhSkeleton(tuple(names), tuple(parents), np.array(offsets, dtype=np.float64),
                       tuple(channels), tuple(first))


def parse_bvh(text: str | bytes) -> Bvh:
    """Parse a whole BVH file. Raises ValueError naming the problem on malformed input."""
    if isinstance(text, bytes):
        text = text.decode("latin-1")
    if not text.lstrip().startswith("HIERARCHY"):
        raise ValueError("not a BVH file: it does not start with HIERARCHY")
    found = _MOTION.search(text)
    if not found:
        raise ValueError("BVH file has no MOTION section (truncated file?)")
    skeleton = _parse_hierarchy(text[:found.start()].split())
    lines = text[found.start():].split("\n", 3)
    if len(lines) < 3:
        raise ValueError("BVH MOTION section ends before 'Frames:' and 'Frame Time:'")
    frames_line, time_line = lines[1].split(), lines[2].split()
    if frames_line[:1] != ["Frames:"] or len(frames_line) != 2 or not frames_line[1].isdigit():
        raise ValueError(f"BVH MOTION: expected 'Frames: N', got {lines[1].strip()!r}")
    if time_line[:2] != ["Frame", "Time:"] or len(time_line) != 3:
        raise ValueError(f"BVH MOTION: expected 'Frame Time: dt', got {lines[2].strip()!r}")
    num_frames = int(frames_line[1])
    try:
        frame_time = float(time_line[2])
    except ValueError:
        raise ValueError(f"BVH MOTION: bad frame time {time_line[2]!r}") from None
    if not frame_time > 0:
        raise ValueError(f"BVH MOTION: frame time must be positive, got {frame_time}")
    rows = lines[3].strip() if len(lines) > 3 else ""
    if not rows:
        raise ValueError("BVH MOTION section has no frames")
    try:
        motion = np.loadtxt(rows.splitlines(), dtype=np.float64, ndmin=2)
    except ValueError as err:
        raise ValueError(f"BVH motion data is malformed: {err}") from None
    if motion.shape[1] != skeleton.num_channels:
        raise ValueError(f"BVH motion rows have {motion.shape[1]} values, the hierarchy declares "
                         f"{skeleton.num_channels} channels")
    if motion.shape[0] != num_frames:
        raise ValueError(f"BVH declares {num_frames} frames but holds {motion.shape[0]} (truncated file?)")
    if not np.isfinite(motion).all():
        raise ValueError("BVH motion data holds NaN or infinite values")
    return Bvh(skeleton, motion, frame_time)


def bvh_positions(bvh: Bvh, frames: np.ndarray | None = None,
                  joints: Sequence[str] | None = None) -> np.ndarray:
    """Global positions (F', J, 3) in file units of the given frames (all when None).

    Only `joints` and their ancestors are computed (all when None); the other nodes are NaN.
    """
    skel = bvh.skeleton
    motion = bvh.motion if frames is None else bvh.motion[frames]
    num_frames, num_nodes = motion.shape[0], len(skel.names)
    rotations = np.broadcast_to(np.eye(3), (num_frames, num_nodes, 3, 3)).copy()
    offsets = np.broadcast_to(skel.offsets, (num_frames, num_nodes, 3)).copy()
    nodes = None if joints is None else [skel.index(n) for n in joints]
    todo = range(num_nodes) if nodes is None else with_ancestors(skel.parents, nodes)
    for j in todo:
        node_channels = skel.channels[j]
        axes, rot_cols = "", []
        for k, channel in enumerate(node_channels):
            col = skel.first_column[j] + k
            if channel in _POSITION:
                offsets[:, j, _POSITION[channel]] = motion[:, col]
            else:
                axes += _ROTATION[channel]
                rot_cols.append(col)
        if axes:
            rotations[:, j] = euler_matrices(motion[:, rot_cols], axes)
    return forward_kinematics(skel.parents, rotations, offsets, nodes)


def add_sites(bvh: Bvh, sites: dict[str, tuple[str, Sequence[float]]]) -> Bvh:
    """A copy of `bvh` with extra end sites: name -> (parent joint, offset in its frame)."""
    if not sites:
        return bvh
    skel = bvh.skeleton
    names, parents = list(skel.names), list(skel.parents)
    offsets, channels, first = [skel.offsets], list(skel.channels), list(skel.first_column)
    for name, (parent, offset) in sites.items():
        if name in names:
            raise ValueError(f"BVH skeleton already has a node {name!r}")
        names.append(name)
        parents.append(skel.index(parent))
        offsets.append(np.asarray(offset, dtype=np.float64)[None])
        channels.append(())
        first.append(skel.num_channels)
    grown = BvhSkeleton(tuple(names), tuple(parents), np.concatenate(offsets), tuple(channels), tuple(first))
    return Bvh(grown, bvh.motion, bvh.frame_time)
