"""Time the mocap readers on the full archives: clips, frames, skipped (with reasons), seconds, and
the share of frames that pass the handedness check (left x up along the feet) per clip.

    python scripts/bench_readers.py [source ...]     (default: every source; needs ../shared/data)
"""
import sys
import time
from collections import Counter

from tricmotion.data.retarget import left_is_left
from tricmotion.data.sources import ARCHIVES, SOURCES, RawClip, iter_source
from tricmotion.paths import shared_dir


def main(sources: list[str]) -> None:
    data = shared_dir() / "data"
    if not data.is_dir():
        sys.exit(f"no {data}: the benchmark needs the full archives")
    total = 0.0
    for source in sources:
        start = time.perf_counter()
        clips = frames = 0
        handed: list[float] = []   # per clip, the fraction of frames whose left is on the left
        skipped: Counter = Counter()
        for clip in iter_source(source, data / ARCHIVES[source]):
            if isinstance(clip, RawClip):
                clips += 1
                frames += len(clip.joints)
                handed.append(float(left_is_left(clip.joints).mean()))
            else:
                skipped[clip.reason] += 1
                print(f"  skipped {clip.clip_id}: {clip.reason}")
        seconds = time.perf_counter() - start
        total += seconds
        print(f"{source:10s} clips {clips:5d}  frames@20fps {frames:7d} ({frames / 20 / 3600:.2f} h)  "
              f"skipped {sum(skipped.values()):3d}  {seconds:6.1f} s  left-is-left: mean {sum(handed) / max(clips, 1):.3f}, "
              f"worst clip {min(handed, default=1):.2f}", flush=True)
    print(f"total {total:.1f} s")


if __name__ == "__main__":
    main(sys.argv[1:] or list(SOURCES))
