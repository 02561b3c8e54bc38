"""Read the members of a .tar.xz archive in one streaming pass, never unpacking to disk.

xz cannot seek, so every pass decompresses the whole archive. `iter_members` is the one pass a
reader makes; `list_members` (names only, for progress bars) keeps its answer in the cache folder,
keyed by the archive's name, size and modification time, so only the first call pays for it.
"""
import lzma
import tarfile
import zlib
from pathlib import Path
from typing import Callable, Iterator

from tricmotion.files import write_atomic
from tricmotion.paths import cache_dir


READ_ERRORS = (tarfile.TarError, EOFError, lzma.LZMAError, zlib.error)


def _damaged(archive: Path, err: Exception) -> ValueError:
    return ValueError(f"{Path(archive).name} is truncated or corrupt ({type(err).__name__}: {err}): "
                      f"replace it with an intact copy")


def iter_members(archive: Path, wanted: Callable[[str], bool]) -> Iterator[tuple[str, bytes]]:
    """Yield (member name, bytes) of each regular file whose name passes `wanted`, in archive order.
    A truncated or corrupt archive is a ValueError that names it."""
    try:
        with tarfile.open(archive, mode="r|xz") as tar:
            for info in tar:
                if info.isfile() and wanted(info.name):
                    handle = tar.extractfile(info)
                    if handle is None:
                        raise ValueError(f"{archive.name}: member {info.name} cannot be read")
                    yield info.name, handle.read()
    except READ_ERRORS as err:
        raise _damaged(archive, err) from None


def _listing_path(archive: Path) -> Path:
    stat = archive.stat()
    return cache_dir() / "archive-listings" / f"{archive.name}.{stat.st_size}.{int(stat.st_mtime)}.txt"


def list_members(archive: Path) -> list[str]:
    """Names of the regular files in `archive`, in archive order (cached after the first call)."""
    archive = Path(archive)
    cached = _listing_path(archive)
    if cached.exists():
        return cached.read_text().splitlines()
    try:
        with tarfile.open(archive, mode="r|xz") as tar:
            names = [info.name for info in tar if info.isfile()]
    except READ_ERRORS as err:
        raise _damaged(archive, err) from None
    try:
        write_atomic(cached, ("\n".join(names) + "\n").encode())
    except OSError:
        pass  # a read-only cache only costs speed
    return names


def pack_folder(folder: Path, archive: Path, skip: tuple[str, ...] = ("LICENSE.md",)) -> Path:
    """Write `folder` as a .tar.xz whose member paths are relative to it (e.g. the trimmed test
    fixtures, laid out like the real source archives). Files named in `skip` are left out."""
    folder, archive = Path(folder), Path(archive)
    with tarfile.open(archive, "w:xz") as tar:
        for path in sorted(folder.rglob("*")):
            if path.is_file() and path.name not in skip:
                tar.add(path, arcname=str(path.relative_to(folder)))
    return archive
