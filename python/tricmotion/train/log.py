"""What a run writes while it trains (rank 0 only): a CSV row per step with every loss term,
TensorBoard scalars when tensorboard is installed, and a tqdm progress bar (steps/s, ETA, loss)."""
from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

from tqdm.auto import tqdm

from tricmotion.files import write_atomic


def truncate_csv(path: Path, last_step: int) -> None:
    """Keep the header and the rows with step <= last_step (a resumed run rewrites the rest)."""
    path = Path(path)
    if not path.is_file():
        return
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        return
    kept = [rows[0]] + [r for r in rows[1:] if r and int(r[0]) <= last_step]
    text = io.StringIO(newline="")
    csv.writer(text).writerows(kept)
    write_atomic(path, text.getvalue().encode())


class RunLog:
    """Columns are fixed by the first row written (or the existing file's header on resume)."""

    def __init__(self, run_dir: Path, start_step: int, total_steps: int, enabled: bool = True,
                 bar: bool = True):
        self.enabled = enabled
        self.path = Path(run_dir) / "log.csv"
        self.columns: list[str] | None = None
        self.writer = self.file = self.tb = self.bar = None
        if not enabled:
            return
        truncate_csv(self.path, start_step)
        if self.path.is_file():
            with open(self.path, newline="") as f:
                header = next(csv.reader(f), None)
            self.columns = header or None
        self.file = open(self.path, "a", newline="")
        self.writer = csv.writer(self.file)
        try:
            from torch.utils.tensorboard import SummaryWriter
            self.tb = SummaryWriter(str(Path(run_dir) / "tensorboard"), purge_step=start_step + 1)
        except ImportError:
            self.tb = None
        self.bar = tqdm(total=total_steps, initial=start_step, desc="train", unit="step", disable=not bar,
                        dynamic_ncols=True, file=sys.stderr, smoothing=0.1)

    def step(self, step: int, values: dict[str, float]) -> None:
        if not self.enabled:
            return
        row = {"step": step, **values}
        if self.columns is None:
            self.columns = list(row)
            self.writer.writerow(self.columns)
        self.writer.writerow([_fmt(row.get(c, "")) for c in self.columns])
        self.file.flush()
        if self.tb is not None:
            for k, v in values.items():
                self.tb.add_scalar(f"train/{k}", v, step)
        self.bar.set_postfix(loss=f"{values['loss']:.4f}", refresh=False)
        self.bar.update(1)

    def message(self, text: str) -> None:
        if self.enabled:
            self.bar.write(text) if not self.bar.disable else print(text, file=sys.stderr)

    def close(self) -> None:
        if not self.enabled:
            return
        self.bar.close()
        self.file.close()
        if self.tb is not None:
            self.tb.close()


def _fmt(v) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)
