"""The three mocap sources as streams of labelled clips on the t2m skeleton (metres, Y up, 20 fps).

Each source is read from its .tar.xz in one streaming pass. A clip is held back only until the
label files it needs have streamed past (Bandai: its JSON and its set's cfg/ lists, which come
after the data; HDM05: labels.csv, at the end; CMU: trials.json or dance/labels.csv), then
yielded in archive order. A file that cannot be read or retargeted becomes a SkippedClip with
the reason. Nothing here windows, mirrors, filters or captions: that is the data build's job.
"""
import csv
import io
import json
import re
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Callable, Iterator, TypeVar

import numpy as np

from tricmotion.data.archive import iter_members, list_members
from tricmotion.data.asfamc import AsfSkeleton, asf_positions, parse_amc, parse_asf
from tricmotion.data.asfamc import add_sites as add_asf_sites
from tricmotion.data.bvh import Bvh, add_sites, bvh_positions, parse_bvh
from tricmotion.data.retarget import (RIGS, Rig, apply_joint_map, check_plausible, is_t_pose,
                                      resampling, snap_fps)

T = TypeVar("T")
SOURCES = ("bandai", "hdm05", "cmu", "cmu-dance")
ARCHIVES = {
    "bandai": "bandai-namco-research-motion.tar.xz",
    "hdm05": "hdm05-cuts.tar.xz",
    "cmu": "cmu-mocap-subset.tar.xz",
    "cmu-dance": "cmu-mocap-subset.tar.xz",
}


@dataclass
class RawClip:
    source: str          # "bandai" | "hdm05" | "cmu" | "cmu-dance"
    clip_id: str         # unique, filesystem-safe, stable across runs
    joints: np.ndarray   # (T, 22, 3) float32, t2m joint order, metres, Y up, 20 fps
    labels: dict         # source, content, style, dataset, description, sentences
    member: str          # archive member it came from
    fps_in: float


@dataclass
class SkippedClip:
    source: str
    clip_id: str
    member: str
    reason: str


def make_labels(source: str, content: str | None = None, style: str | None = None,
                dataset: str | None = None, description: str | None = None,
                sentences: list[str] | None = None) -> dict:
    return {"source": source, "content": content, "style": style, "dataset": dataset,
            "description": description, "sentences": list(sentences or [])}


# ---- from a parsed file to t2m joints ---------------------------------------------------------

def bvh_to_t2m(bvh: Bvh, rig: Rig, drop_t_pose: bool = False) -> np.ndarray:
    """BVH -> (T, 22, 3) float32 at 20 fps. FK runs only on the frames resampling needs."""
    bvh = add_sites(bvh, rig.sites)
    names = bvh.skeleton.names
    start = 0
    if drop_t_pose and bvh.num_frames > 1:
        first = apply_joint_map(bvh_positions(bvh, np.array([0]), rig.nodes), names, rig)
        start = int(is_t_pose(first[0]))
    rs = resampling(bvh.num_frames - start, snap_fps(bvh.fps))
    positions = bvh_positions(bvh, rs.frames + start, rig.nodes)
    joints = rs.apply(apply_joint_map(positions, names, rig), rs.frames)
    check_plausible(joints)
    return joints.astype(np.float32)


def amc_to_t2m(skeleton: AsfSkeleton, motion: np.ndarray, fps: float, rig: Rig) -> np.ndarray:
    """ASF skeleton + AMC motion (F, C) -> (T, 22, 3) float32 at 20 fps."""
    skeleton = add_asf_sites(skeleton, rig.sites)
    rs = resampling(motion.shape[0], fps)
    positions = asf_positions(skeleton, motion, rs.frames, rig.nodes)
    # the rig's metres_per_unit is the Acclaim default; honour the file's own unit
    scaled = Rig(rig.name, rig.joint_map, skeleton.metres_per_unit)
    joints = rs.apply(apply_joint_map(positions, skeleton.names, scaled), rs.frames)
    check_plausible(joints)
    return joints.astype(np.float32)


def _read_bvh(data: bytes, rig_for: Callable[[Bvh], Rig], drop_t_pose: bool = False) -> tuple[np.ndarray, float]:
    """BVH bytes -> (t2m joints at 20 fps, the file's frame rate), with the rig `rig_for` picks."""
    bvh = parse_bvh(data)
    return bvh_to_t2m(bvh, rig_for(bvh), drop_t_pose), snap_fps(bvh.fps)


def _attempt(read: Callable[[], T]) -> T | str:
    """Run a reader; a ValueError (bad input) becomes its message, anything else propagates."""
    try:
        return read()
    except ValueError as err:
        return str(err) or type(err).__name__


# ---- Bandai Namco Research Motion -------------------------------------------------------------

_BANDAI_NAME = re.compile(r"^dataset-(\d)_([a-z-]+)_([a-z-]+)_(\d+)$")


def _bandai(archive: Path) -> Iterator[RawClip | SkippedClip]:
    def wanted(name: str) -> bool:
        return (("/data/" in name and name.endswith((".bvh", ".json")))
                or name.endswith(("cfg/content_label.txt", "cfg/style_label.txt")))

    cfg: dict[tuple[str, str], list[str]] = {}      # (set, "content"/"style") -> names by id
    label_ids: dict[str, dict] = {}                 # stem -> {"content": id, "style": id}
    clips: dict[str, tuple[str, tuple | str]] = {}  # stem -> (member, (joints, fps) or reason)

    def finish(stem: str, final: bool = False) -> RawClip | SkippedClip | None:
        member, result = clips[stem]
        m = _BANDAI_NAME.match(stem)
        if m is None:
            clips.pop(stem)
            return SkippedClip("bandai", "bandai_" + re.sub(r"[^A-Za-z0-9_-]", "-", stem), member,
                               "file name is not dataset-N_{content}_{style}_{id}")
        dataset, content, style, take = m.groups()
        clip_id = f"bandai_{dataset}_{content}_{style}_{take}"
        ready = stem in label_ids and (dataset, "content") in cfg and (dataset, "style") in cfg
        if not ready and not final:
            return None
        clips.pop(stem)
        if isinstance(result, str):
            return SkippedClip("bandai", clip_id, member, result)
        if ready:  # the JSON ids must name the same content and style as the file name
            ids = label_ids[stem]
            names = [cfg[(dataset, key)][ids[key]] if 0 <= ids.get(key, -1) < len(cfg[(dataset, key)])
                     else None for key in ("content", "style")]
            if names != [f"dataset-{dataset}_{content}", f"dataset-{dataset}_{style}"]:
                return SkippedClip("bandai", clip_id, member,
                                   f"label JSON {ids} names {names}, the file name {content}/{style}")
        return RawClip("bandai", clip_id, result[0], make_labels("bandai", content, style, dataset),
                       member, result[1])

    for name, data in iter_members(archive, wanted):
        path = PurePosixPath(name)
        if path.suffix == ".bvh":
            stem = path.stem
            clips[stem] = (name, _attempt(lambda: _read_bvh(data, lambda bvh: RIGS["bandai"])))
            candidates = [stem]
        elif path.suffix == ".json":
            try:
                label_ids[path.stem] = json.loads(data)
            except ValueError:
                label_ids[path.stem] = {}
            candidates = [path.stem] if path.stem in clips else []
        else:
            m = re.search(r"Motiondataset-(\d)", name)
            if m is None:
                continue
            key = "content" if path.name == "content_label.txt" else "style"
            cfg[(m.group(1), key)] = [ln.strip() for ln in data.decode().splitlines() if ln.strip()]
            candidates = [s for s in clips if s.startswith(f"dataset-{m.group(1)}_")]
        for stem in candidates:
            if stem in clips:
                done = finish(stem)
                if done is not None:
                    yield done
    for stem in list(clips):
        yield finish(stem, final=True)


# ---- HDM05 ------------------------------------------------------------------------------------

def _hdm05_content(hdm05_class: str) -> str:
    """HDM05 class -> its motion: 'kickLFront1Reps' -> 'kickLFront', 'sneak2StepsLStart' -> 'sneak'."""
    return re.sub(r"\d+(Reps|hops|Steps).*$", "", hdm05_class)


def _hdm05(archive: Path) -> Iterator[RawClip | SkippedClip]:
    def wanted(name: str) -> bool:
        return name.lower().endswith((".asf", ".amc")) or name.endswith("/labels.csv")

    root = None
    skeletons: dict[str, AsfSkeleton | str] = {}    # ASF path -> skeleton or reason
    waiting: dict[str, list[tuple[str, bytes]]] = {}  # ASF path -> AMC members held until it comes
    clips: list[tuple[str, tuple | str]] = []   # (member, (joints, frames, fps) or reason)
    labels: dict[str, dict] = {}

    def read_amc(member: str, data: bytes, asf: str) -> None:
        skel = skeletons[asf]
        fps = re.search(r"_(\d+)$", PurePosixPath(member).stem)   # HDM05 names end in _<fps>
        if isinstance(skel, str):
            clips.append((member, f"its skeleton {asf} is unreadable: {skel}"))
        elif fps is None:
            clips.append((member, "file name does not end in _<fps>"))
        else:
            rate = float(fps.group(1))

            def read() -> tuple[np.ndarray, int, float]:
                motion = parse_amc(data, skel)
                return amc_to_t2m(skel, motion, rate, RIGS["hdm05"]), len(motion), rate

            clips.append((member, _attempt(read)))

    for name, data in iter_members(archive, wanted):
        path = PurePosixPath(name)
        root = root or path.parts[0]
        rel = str(path.relative_to(root))
        if name.endswith("/labels.csv"):
            labels = {row["file"]: row for row in csv.DictReader(io.StringIO(data.decode()))}
        elif path.suffix.lower() == ".asf":
            skeletons[rel] = _attempt(lambda: parse_asf(data))
            for member, amc in waiting.pop(rel, []):
                read_amc(member, amc, rel)
        else:
            actor = path.name.split("_")[1] if path.name.count("_") >= 2 else ""
            asf = str(path.parent.relative_to(root) / f"HDM_{actor}.asf")
            if asf in skeletons:
                read_amc(name, data, asf)
            else:
                waiting.setdefault(asf, []).append((name, data))
    for asf, members in waiting.items():
        for member, _ in members:
            clips.append((member, f"no skeleton {asf} in the archive"))

    for member, result in clips:
        path = PurePosixPath(member)
        rel = str(path.relative_to(path.parts[0]))
        row = labels.get(rel)
        stem = re.sub(r"_\d+$", "", path.stem)            # HDM_bd_kickLFront1Reps_003
        clip_id = "hdm05_" + re.sub(r"^HDM_", "", stem)
        if row is None:
            yield SkippedClip("hdm05", clip_id, member, "not listed in labels.csv")
        elif row["asf"] != str(path.parent.relative_to(path.parts[0]) / f"HDM_{row['actor']}.asf"):
            yield SkippedClip("hdm05", clip_id, member, f"labels.csv pairs it with {row['asf']}")
        elif isinstance(result, str):
            yield SkippedClip("hdm05", clip_id, member, result)
        elif (result[1], result[2]) != (int(row["frames"]), float(row["fps"])):
            yield SkippedClip("hdm05", clip_id, member, f"holds {result[1]} frames at {result[2]} fps, "
                              f"labels.csv says {row['frames']} at {row['fps']} (truncated file?)")
        else:
            yield RawClip("hdm05", clip_id, result[0],
                          make_labels("hdm05", _hdm05_content(row["hdm05_class"]), dataset=row["actor"]),
                          member, result[2])


# ---- CMU --------------------------------------------------------------------------------------

def _cmu_rig(bvh: Bvh) -> Rig:
    """CMU ships two rigs: the Daz-friendly one (hip, abdomen, ...) and an ASF conversion (16_*)."""
    return RIGS["cmu-asf"] if "lfemur" in bvh.skeleton.names else RIGS["cmu-daz"]




def _cmu(archive: Path, dance: bool) -> Iterator[RawClip | SkippedClip]:
    source = "cmu-dance" if dance else "cmu"
    folder = "/dance/" if dance else "/bvh/"
    label_file = "dance/labels.csv" if dance else "trials.json"

    def wanted(name: str) -> bool:
        return (folder in name and name.endswith(".bvh")) or name.endswith("/" + label_file)

    clips: list[tuple[str, tuple[np.ndarray, float] | str]] = []
    labels: dict[str, dict] = {}
    for name, data in iter_members(archive, wanted):
        if name.endswith(".bvh"):
            clips.append((name, _attempt(lambda: _read_bvh(data, _cmu_rig, drop_t_pose=True))))
        elif dance:
            labels = {row["file"]: row for row in csv.DictReader(io.StringIO(data.decode()))}
        else:
            labels = {row["file"]: row for row in json.loads(data)}
    for member, result in clips:
        path = PurePosixPath(member)
        rel = str(path.relative_to(path.parts[0]))
        clip_id = (f"cmu_dance_{path.parent.name}_{path.stem}" if dance else f"cmu_{path.stem}")
        row = labels.get(rel)
        if row is None:
            yield SkippedClip(source, clip_id, member, f"not listed in {label_file}")
            continue
        if isinstance(result, str):
            yield SkippedClip(source, clip_id, member, result)
            continue
        joints, fps = result
        if abs(float(row.get("source_fps", row.get("fps", fps))) - fps) > 0.5:
            yield SkippedClip(source, clip_id, member, f"{label_file} gives another frame rate than the file ({fps})")
            continue
        if dance:
            lab = make_labels(source, content=row["label_folder"])
        else:
            lab = make_labels(source, content=row["cmu_description"], dataset=row["trial"].split("_")[0],
                              description=row["cmu_description"], sentences=row["kitml_texts"])
        yield RawClip(source, clip_id, joints, lab, member, fps)


# ---- public -----------------------------------------------------------------------------------

_READERS = {
    "bandai": _bandai,
    "hdm05": _hdm05,
    "cmu": lambda archive: _cmu(archive, dance=False),
    "cmu-dance": lambda archive: _cmu(archive, dance=True),
}


def _check_source(source: str, archive: Path) -> Path:
    if source not in _READERS:
        raise ValueError(f"unknown source {source!r}: expected one of {SOURCES}")
    archive = Path(archive)
    if not archive.is_file():
        raise ValueError(f"{source}: archive {archive} not found (expected {ARCHIVES[source]})")
    return archive


def iter_source(source: str, archive: Path, limit: int | None = None) -> Iterator[RawClip | SkippedClip]:
    """Every clip of `source` in `archive` (RawClip, or SkippedClip with the reason), at most `limit`."""
    archive = _check_source(source, archive)
    if limit is not None and limit <= 0:
        return
    for n, clip in enumerate(_READERS[source](archive), start=1):
        yield clip
        if limit is not None and n >= limit:
            return


def _is_clip_member(source: str, name: str) -> bool:
    if source == "bandai":
        return "/data/" in name and name.endswith(".bvh")
    if source == "hdm05":
        return name.lower().endswith(".amc")
    folder = "/dance/" if source == "cmu-dance" else "/bvh/"
    return folder in name and name.endswith(".bvh")


def count_clips(source: str, archive: Path) -> int:
    """How many clips `iter_source` will yield (from the member listing, cached after one pass)."""
    archive = _check_source(source, archive)
    return sum(_is_clip_member(source, n) for n in list_members(archive))
