"""``workbench data synth | inspect | convert | realism``: dataset tools."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, ClassVar, Union

import tyro

from ckanio.data.synthetic.generate import GENERATOR_VERSION, SyntheticSpec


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
    version: int = GENERATOR_VERSION
    """Generator version: 4 (the default since 2026-12-17: version 3 with a hand that passes on only a part of the
    trunk's motion, as a steady hand does), 5 (version 4 with the gait's surge in the real walkers' phase: the
    forward acceleration leads the vertical, as on the OxIOD walks; not the default yet), 3 (walkers, curving paths and a rocking hand, calibrated on the shared
    OxIOD walks), 2 (the gait calibrated against real phone walks, the default before) or 1 (before 2026-12-16)."""
    rate_hz: float = 200.0
    """Sample rate of the IMU and ground truth (200, or 100 as OxIOD and RNIN)."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.data.synthetic.generate import (
            SynthConfig,
            check_target,
            write_dataset,
        )
        from ckanio.data.synthetic.versions import VERSION_CONFIGS
        from ckanio.utils.errors import UsageError
        from ckanio.utils.progress import Progress

        if self.version not in VERSION_CONFIGS:
            raise UsageError(f"--version must be one of {', '.join(map(str, VERSION_CONFIGS))}, got {self.version}")
        if not 20.0 <= self.rate_hz <= 1000.0:
            raise UsageError(f"--rate-hz must be between 20 and 1000, got {self.rate_hz:g}")
        cfg = SynthConfig.of(self.version, duration_s=self.duration, rate_hz=self.rate_hz)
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


@dataclass
class RealismArgs:
    """The gait statistics of datasets side by side (step frequency against speed, |acc| and gyro spectra,
    |acc| per placement, turn rates, speeds, standing time): an HTML report, the figures as plotly JSON and a
    summary JSON. How the synthetic generator is judged against real walks."""
    paths: tyro.conf.Positional[list[Annotated[str, tyro.conf.arg(metavar="KIND:PATH")]]]
    """Datasets to compare, KIND:PATH or bare PATHs (any reader; synthetic folders too)."""
    out: Path = Path("sessions/realism")
    """Report folder (absent or empty; written only when every dataset was read)."""
    label: list[str] = field(default_factory=list)
    """One name per dataset, in order (default: the folder names)."""
    reference: str | None = None
    """The dataset (a label) every other is measured against (default: the first not given as synthetic:)."""
    quiet: bool = False
    """No progress output."""

    def __call__(self) -> int:
        from ckanio.data.dataset import DataSpec
        from ckanio.data.gait import dataset_gait
        from ckanio.data.realism import reference_label
        from ckanio.storage.ownership import check_output_dir, claim_dir
        from ckanio.utils.errors import UsageError
        from ckanio.utils.progress import Progress
        from workbench.reports.realism_report import write_realism

        if self.label and len(self.label) != len(self.paths):
            raise UsageError(f"--label gives {len(self.label)} names for {len(self.paths)} datasets")
        labels = self.label or [Path(DataSpec.parse(p).path).name or p for p in self.paths]
        if len(set(labels)) != len(labels):
            raise UsageError(f"two datasets have the same name ({', '.join(labels)}); name them with --label")
        reference = self.reference or reference_label(dict(zip(labels, self.paths)))
        if reference not in labels:
            raise UsageError(f"--reference {reference!r} is not one of the datasets ({', '.join(labels)})")
        check_output_dir(self.out, "realism")  # before any work: a user's folder is never written into
        datasets = {}
        bar = Progress("gait statistics", len(self.paths), "dataset", self.quiet)
        for i, (label, spec) in enumerate(zip(labels, self.paths)):
            datasets[label] = dataset_gait(spec)
            bar.update(i + 1, label)
        claim_dir(self.out, "realism")
        paths = write_realism(datasets, self.out, reference)
        for label, (_, s) in datasets.items():
            print(f"{label}: {s['walks']} walks, {s['speed_median_m_s']:.2f} m/s, {s['step_hz_median']:.2f} Hz "
                  f"({s['cadence_line']['at_0.8_m_s_hz']:.2f} Hz at 0.8 m/s), |acc| std {s['acc_std_walking_m_s2']:.2f} m/s^2")
        from workbench.reports.realism_report import distance_table, realism_distances
        print("\n" + "\n".join(distance_table(realism_distances(datasets, reference), reference)))
        print(f"report: {paths['html']}")
        return 0


def _sub(name: str):
    return tyro.conf.subcommand(name, prefix_name=False)


@dataclass
class DataArgs:
    """Dataset tools: write the synthetic walks, inspect a dataset, convert one to ckanio's HDF5 layout, compare
    datasets' gait (realism)."""
    subcommands: ClassVar[tuple[str, ...]] = ("synth", "inspect", "convert", "realism")
    command: Annotated[Union[Annotated[SynthArgs, _sub("synth")], Annotated[InspectDataArgs, _sub("inspect")],
                             Annotated[ConvertArgs, _sub("convert")], Annotated[RealismArgs, _sub("realism")]],
                       tyro.conf.OmitArgPrefixes] = field(
        default=tyro.MISSING)  # type: ignore[assignment]

    def __call__(self) -> int:
        return self.command()
