"""Acclaim ASF (skeleton) / AMC (motion) reader with forward kinematics on all frames at once.

ASF gives each bone a direction and length in the global rest frame, an `axis` (the bone's local
frame C, Euler angles in the listed order) and its degrees of freedom. A bone's local rotation in
a frame is L = C @ M @ C^T, with M built from its AMC values, the first listed dof applied first
(`rx ry rz` -> M = Rz @ Ry @ Rx); its global rotation is the parent's times L, and its END sits at
the parent's end plus that global rotation applied to direction * length. Positions are reported
at bone ends ("root" is the root position) in file units; `AsfSkeleton.metres_per_unit` converts.
"""
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from tricmotion.data.kinematics import euler_matrices, forward_kinematics

_INCH = 0.0254
_DOF_AXES = {"rx": "X", "ry": "Y", "rz": "Z"}
_TRANSLATION = {"tx": 0, "ty": 1, "tz": 2}


@dataclass(frozen=True)
class AsfSkeleton:
    names: tuple[str, ...]            # (J,) "root" first, then bones, parents before children
    parents: tuple[int, ...]          # (J,) -1 for the root
    vectors: np.ndarray               # (J, 3) direction * length of each bone (root: zeros), file units
    axes: np.ndarray                  # (J, 3, 3) local frame C of each bone (root: its orientation)
    dofs: tuple[tuple[str, ...], ...]  # (J,) AMC values of each node, in file order (root: "tx".."rz")
    length_unit: float                # ASF `:units length` (lengths are inches * this)
    degrees: bool                     # ASF `:units angle deg` (else radians)

    @property
    def metres_per_unit(self) -> float:
        return _INCH / self.length_unit

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise ValueError(f"ASF skeleton has no bone {name!r}") from None


def _sections(text: str) -> dict[str, list[list[str]]]:
    """Split an ASF into its ':keyword' sections, each a list of tokenised lines."""
    sections: dict[str, list[list[str]]] = {}
    current = None
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith(":"):
            head = line.split(None, 1)
            current = head[0][1:].lower()
            sections[current] = [head[1].split()] if len(head) > 1 else []
        elif current is not None:
            sections[current].append(line.split())
    return sections


def _floats(words: Sequence[str], count: int, what: str) -> list[float]:
    try:
        values = [float(w) for w in words[:count]]
    except ValueError:
        raise ValueError(f"ASF {what}: expected numbers, got {' '.join(words)!r}") from None
    if len(values) != count:
        raise ValueError(f"ASF {what}: expected {count} numbers, got {len(values)}")
    return values


def _axis_matrix(angles: list[float], order: str, degrees: bool) -> np.ndarray:
    """C from an ASF `axis a b c XYZ` line: the first listed axis applied first."""
    order = order.upper()
    if sorted(order) != ["X", "Y", "Z"]:
        raise ValueError(f"ASF axis order {order!r} is not a permutation of XYZ")
    deg = np.asarray(angles) if degrees else np.rad2deg(angles)
    return euler_matrices(deg[::-1], order[::-1])


def parse_asf(text: str | bytes) -> AsfSkeleton:
    """Parse an ASF skeleton. Raises ValueError naming the problem on malformed input."""
    if isinstance(text, bytes):
        text = text.decode("latin-1")
    sec = _sections(text)
    for need in ("root", "bonedata", "hierarchy"):
        if need not in sec:
            raise ValueError(f"ASF file lacks its :{need} section (truncated file?)")
    units = {words[0].lower(): words[1] for words in sec.get("units", []) if len(words) >= 2}
    length_unit = float(units.get("length", 1.0))
    degrees = units.get("angle", "deg").lower().startswith("deg")

    root = {words[0].lower(): words[1:] for words in sec["root"] if words}
    root_order = tuple(w.lower() for w in root.get("order", "TX TY TZ RX RY RZ".split()))
    if sorted(root_order) != ["rx", "ry", "rz", "tx", "ty", "tz"]:
        raise ValueError(f"ASF root order {root_order} must hold TX TY TZ RX RY RZ")
    root_axis = root.get("axis", ["XYZ"])[0]
    root_frame = _axis_matrix(_floats(root.get("orientation", ["0", "0", "0"]), 3, "root orientation"),
                              root_axis, degrees)

    bones: dict[str, dict] = {}
    bone: dict | None = None
    for words in sec["bonedata"]:
        key = words[0].lower()
        if key == "begin":
            bone = {"dof": ()}
        elif key == "end":
            if bone is None or "name" not in bone:
                raise ValueError("ASF bonedata: a bone block without a name")
            for need in ("direction", "length", "axis"):
                if need not in bone:
                    raise ValueError(f"ASF bone {bone['name']!r} lacks its {need}")
            bones[bone["name"]] = bone
            bone = None
        elif bone is None:
            raise ValueError(f"ASF bonedata: {key!r} outside a begin/end block")
        elif key == "name":
            bone["name"] = words[1]
        elif key == "direction":
            bone["direction"] = _floats(words[1:], 3, f"direction of {bone.get('name')}")
        elif key == "length":
            bone["length"] = _floats(words[1:], 1, f"length of {bone.get('name')}")[0]
        elif key == "axis":
            if len(words) != 5:
                raise ValueError(f"ASF axis of {bone.get('name')}: expected 3 angles and an order")
            bone["axis"] = _axis_matrix(_floats(words[1:4], 3, "axis"), words[4], degrees)
        elif key == "dof":
            dof = tuple(w.lower() for w in words[1:])
            unknown = [d for d in dof if d not in _DOF_AXES]
            if unknown:
                raise ValueError(f"ASF bone {bone.get('name')!r}: unsupported dof {unknown}")
            bone["dof"] = dof
    if bone is not None:
        raise ValueError("ASF bonedata ends inside a bone block (truncated file?)")

    children: dict[str, list[str]] = {}
    for words in sec["hierarchy"]:
        if words[0].lower() in ("begin", "end"):
            continue
        children.setdefault(words[0], []).extend(words[1:])
    names, parents = ["root"], [-1]
    queue = ["root"]
    while queue:
        parent = queue.pop(0)
        for child in children.get(parent, []):
            if child not in bones:
                raise ValueError(f"ASF hierarchy names an unknown bone {child!r}")
            if child in names:
                raise ValueError(f"ASF hierarchy lists bone {child!r} twice")
            names.append(child)
            parents.append(names.index(parent))
            queue.append(child)
    if len(names) == 1:
        raise ValueError("ASF hierarchy is empty")

    vectors = np.zeros((len(names), 3))
    axes = np.empty((len(names), 3, 3))
    axes[0] = root_frame
    dofs = [root_order]
    for j, name in enumerate(names[1:], start=1):
        b = bones[name]
        direction = np.asarray(b["direction"])
        norm = np.linalg.norm(direction)
        vectors[j] = direction / norm * b["length"] if norm > 0 else 0.0
        axes[j] = b["axis"]
        dofs.append(b["dof"])
    return AsfSkeleton(tuple(names), tuple(parents), vectors, axes, tuple(dofs), length_unit, degrees)


def parse_amc(text: str | bytes, skeleton: AsfSkeleton) -> np.ndarray:
    """Parse AMC motion for `skeleton`: (F, C) values per frame, nodes in skeleton order, each
    node's values in its dof order (the root's 6 first). Every frame must list the same bones in
    the same order (as HDM05 and CMU files do); anything else raises ValueError."""
    if isinstance(text, bytes):
        text = text.decode("latin-1")
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith(("#", ":"))]
    if not lines:
        raise ValueError("AMC file holds no frames")
    # the first frame fixes the layout: its frame number, then one line per bone
    if not lines[0].strip().isdigit():
        raise ValueError(f"AMC: expected a frame number, got {lines[0].strip()[:40]!r}")
    layout = []
    for ln in lines[1:]:
        word = ln.split(None, 1)[0]
        if word.isdigit():
            break
        layout.append(word)
    known = set(skeleton.names)
    unknown = [w for w in layout if w not in known]
    if unknown:
        raise ValueError(f"AMC names bones the ASF lacks: {unknown[:5]}")
    if len(set(layout)) != len(layout):
        raise ValueError("AMC frame lists a bone twice")
    per_line = len(lines) // (len(layout) + 1)
    if len(lines) != per_line * (len(layout) + 1):
        raise ValueError(f"AMC: {len(lines)} lines is not a whole number of {len(layout) + 1}-line frames "
                         "(truncated file?)")
    tokens = np.array(" ".join(lines).split())
    widths = [1] + [1 + len(skeleton.dofs[skeleton.index(w)]) for w in layout]
    row = sum(widths)
    if tokens.size != row * per_line:
        raise ValueError(f"AMC: {tokens.size} values do not fill {per_line} frames of {row} "
                         "(wrong number of values on some line)")
    table = tokens.reshape(per_line, row)
    starts = np.cumsum([0] + widths[:-1])
    for w, s in zip(layout, starts[1:]):
        if not (table[:, s] == w).all():
            raise ValueError(f"AMC frames do not all list bone {w!r} in the same place")
    try:
        numbers = np.array([int(v) for v in table[:, 0]])
    except ValueError:
        raise ValueError("AMC: a frame number is not an integer") from None
    if not (np.diff(numbers) == 1).all():
        raise ValueError("AMC frame numbers are not consecutive")
    value_cols = [c for s, w in zip(starts, widths) for c in range(s + 1, s + w)]
    try:
        values = table[:, value_cols].astype(np.float64)
    except ValueError as err:
        raise ValueError(f"AMC motion data is malformed: {err}") from None
    if not np.isfinite(values).all():
        raise ValueError("AMC motion data holds NaN or infinite values")
    # reorder into skeleton order; bones the AMC omits keep zeros
    if "root" not in layout:
        raise ValueError("AMC frames do not give the root")
    out = np.zeros((per_line, sum(len(d) for d in skeleton.dofs)))
    first = np.cumsum([0] + [len(d) for d in skeleton.dofs[:-1]])
    col = 0
    for w in layout:
        j = skeleton.index(w)
        n = len(skeleton.dofs[j])
        out[:, first[j]:first[j] + n] = values[:, col:col + n]
        col += n
    return out


def asf_positions(skeleton: AsfSkeleton, motion: np.ndarray, frames: np.ndarray | None = None,
                  bones: Sequence[str] | None = None) -> np.ndarray:
    """Bone-end positions (F', J, 3) in file units ("root": the root position) of the given frames.

    Only `bones` and their ancestors are computed (all when None); the others are NaN.
    """
    motion = motion if frames is None else motion[frames]
    num_frames, num_nodes = motion.shape[0], len(skeleton.names)
    first = np.cumsum([0] + [len(d) for d in skeleton.dofs[:-1]])
    scale = 1.0 if skeleton.degrees else 180.0 / np.pi
    local = np.broadcast_to(np.eye(3), (num_frames, num_nodes, 3, 3)).copy()
    offsets = np.zeros((num_frames, num_nodes, 3))
    for j, dof in enumerate(skeleton.dofs):
        cols = first[j] + np.arange(len(dof))
        rot = [(d, c) for d, c in zip(dof, cols) if d in _DOF_AXES]
        if rot:
            # the first listed dof is applied first, so it is the innermost factor
            axes = "".join(_DOF_AXES[d] for d, _ in rot)[::-1]
            m = euler_matrices(motion[:, [c for _, c in rot][::-1]] * scale, axes)
            c_mat = skeleton.axes[j]
            local[:, j] = c_mat @ m @ c_mat.T
        if j == 0:
            for d, c in zip(dof, cols):
                if d in _TRANSLATION:
                    offsets[:, 0, _TRANSLATION[d]] = motion[:, c]
    # a bone's own rotation moves its end: offset = L_j @ vector_j in the parent's frame
    offsets[:, 1:] = np.einsum("fjab,jb->fja", local[:, 1:], skeleton.vectors[1:])
    nodes = None if bones is None else [skeleton.index(b) for b in bones]
    return forward_kinematics(skeleton.parents, local, offsets, nodes)


def add_sites(skeleton: AsfSkeleton, sites: dict[str, tuple[str, Sequence[float]]]) -> AsfSkeleton:
    """A copy with extra points fixed to bones: name -> (bone, offset from the bone's END in the
    skeleton's rest frame, file units). The point moves with the bone's rotation."""
    if not sites:
        return skeleton
    names, parents = list(skeleton.names), list(skeleton.parents)
    vectors, axes, dofs = [skeleton.vectors], [skeleton.axes], list(skeleton.dofs)
    for name, (bone, offset) in sites.items():
        if name in names:
            raise ValueError(f"ASF skeleton already has a node {name!r}")
        names.append(name)
        parents.append(skeleton.index(bone))
        vectors.append(np.asarray(offset, dtype=np.float64)[None])
        axes.append(np.eye(3)[None])
        dofs.append(())
    return AsfSkeleton(tuple(names), tuple(parents), np.concatenate(vectors), np.concatenate(axes),
                       tuple(dofs), skeleton.length_unit, skeleton.degrees)
