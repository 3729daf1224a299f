"""``workbench data synth | inspect | convert``: dataset tools."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, ClassVar, Union

import tyro

from ckanio.data.synthetic.generate import SyntheticSpec


@dataclass
class SynthArgs:
    """Write the synthetic pedestrian dataset in the RoNIN layout."""
    out: Path
    """Dataset root to write (absent or empty; an identical dataset there is reused)."""
    n: int = SyntheticSpec.n_sequences
    """Number of sequences."""
    duration: float = SyntheticSpec.duration_s
    """Seconds per sequence."""
    seed: int = SyntheticSpec.seed
    """Generator seed."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.data.synthetic.generate import (
            SynthConfig,
            check_target,
            write_dataset,
        )
        from ckanio.utils.progress import Progress

        cfg = SynthConfig(duration_s=self.duration)
        if check_target(self.out, self.n, self.seed, cfg):
            print(f"{self.out} already holds these {self.n} sequences of {self.duration:g} s (nothing written)")
            return 0
        bar = Progress("generate synthetic", self.n, "seq", self.quiet)
        root = write_dataset(self.out, self.n, self.seed, cfg, lambda i, n: bar.update(i))
        print(f"wrote {self.n} sequences of {self.duration:g} s in the RoNIN layout to {root} "
              f"(train on it with --data synthetic:{root})")
        return 0


@dataclass
class InspectDataArgs:
    """Per sequence: format, rate, duration, samples, gaps, path length, speeds (and which folders were skipped,
    and why)."""
    path: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="KIND:PATH")]]
    """Dataset, KIND:PATH or a bare PATH (layout auto-detected)."""

    def __call__(self) -> int:
        import pandas as pd

        from ckanio.data.summary import inspect_dataset

        rows = inspect_dataset(self.path)
        with pd.option_context("display.float_format", "{:.2f}".format, "display.width", 200,
                               "display.max_colwidth", 120):
            print(pd.DataFrame(rows).set_index("sequence").to_string())
        bad = [r for r in rows if r["status"] != "ok"]
        return 2 if bad and len(bad) == len(rows) else 0


@dataclass
class ConvertArgs:
    """Write a dataset in ckanio's canonical HDF5 layout."""
    path: tyro.conf.Positional[Annotated[str, tyro.conf.arg(metavar="KIND:PATH")]]
    """Dataset, KIND:PATH or a bare PATH."""
    to: Path
    """Output dataset root."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.data.dataset import load_dataset
        from ckanio.data.formats.canonical import write_canonical
        from ckanio.storage.ownership import check_output_dir, claim_dir
        from ckanio.utils.progress import Progress

        out = Path(self.to)
        check_output_dir(out, "dataset")
        sequences = load_dataset(self.path)  # everything is validated before anything is written
        claim_dir(out, "dataset")
        bar = Progress("convert", len(sequences), "seq", self.quiet)
        for i, seq in enumerate(sequences):
            write_canonical(seq, out / seq.name)
            bar.update(i + 1)
        print(f"wrote {len(sequences)} sequences to {out} (read them back with --data ckanio:{out})")
        return 0


def _sub(name: str):
    return tyro.conf.subcommand(name, prefix_name=False)


@dataclass
class DataArgs:
    """Dataset tools: write the synthetic walks, inspect a dataset, convert one to ckanio's HDF5 layout."""
    subcommands: ClassVar[tuple[str, ...]] = ("synth", "inspect", "convert")
    command: Annotated[Union[Annotated[SynthArgs, _sub("synth")], Annotated[InspectDataArgs, _sub("inspect")],
                             Annotated[ConvertArgs, _sub("convert")]], tyro.conf.OmitArgPrefixes] = field(
        default=tyro.MISSING)  # type: ignore[assignment]

    def __call__(self) -> int:
        return self.command()
