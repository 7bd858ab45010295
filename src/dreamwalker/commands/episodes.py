"""``dreamwalker episodes``: generate a benchmark into a folder."""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

from rich.console import Console

from ..config import apply_overrides, with_benchmark_seed
from ..config import preset as get_preset
from ..data.digest import BenchmarkDigest, canonical_digest
from ..data.generate import house_jobs, write_benchmark
from ..paths import ensure_output_dir
from ..ray_backend import check_backend
from .progress import progress_bar


def run_episodes(
    *,
    out: Path,
    preset: str,
    seed: int,
    workers: int,
    backend: str = "local",
    address: str | None = None,
    overrides: Sequence[str] = (),
) -> dict:
    """Generate the preset's benchmark with ``seed`` into ``out``; returns the manifest.
    ``backend``/``address``: where the houses are generated (``local`` worker processes or
    ``ray`` workers, on the cluster at ``address`` or a local Ray instance); the files do not
    depend on them. ``overrides``: ``--set`` assignments such as
    ``benchmark.train_houses=1000`` (more training houses; the held-out houses and their
    paths stay the same). A killed run resumes: finished houses are kept in ``out``."""
    check_backend(backend, address)  # an unknown backend or a missing ray fails before any work
    console = Console()
    config = apply_overrides(with_benchmark_seed(get_preset(preset), seed), overrides)
    folder = ensure_output_dir(out)
    houses = len(house_jobs(config.benchmark))
    started = time.perf_counter()
    with progress_bar("houses", houses) as advance:
        manifest = write_benchmark(
            folder,
            config.benchmark,
            config.world,
            workers=workers,
            on_house=advance,
            backend=backend,
            address=address,
        )
    seconds = time.perf_counter() - started
    counts = ", ".join(f"{split} {n}" for split, n in manifest["episodes"].items())
    console.print(f"episodes: {counts}; vocabulary {manifest['vocabulary_size']} words")
    console.print(f"wrote {folder} in {seconds:.0f} s ({seconds / houses:.1f} s per house)")
    if overrides:
        short = manifest["digest"]["benchmark"][:12]
        console.print(
            f"benchmark digest {short} (with {', '.join(overrides)}: not a canonical benchmark)"
        )
    else:
        console.print(canonical_verdict(manifest, preset, seed))
    return manifest


def canonical_verdict(manifest: dict, preset: str, seed: int) -> str:
    """One line: the benchmark's digest and whether it is the committed canonical one."""
    ours = BenchmarkDigest(manifest["digest"]["benchmark"], manifest["digest"]["files"])
    canonical = canonical_digest(preset, seed)
    if canonical is None:
        return f"benchmark digest {ours.short} (no canonical digest is committed for this setting)"
    if canonical.benchmark == ours.benchmark:
        return f"benchmark digest {ours.short}: the canonical {preset} benchmark"
    differ = ", ".join(ours.differences(canonical))
    return (
        f"[red]benchmark digest {ours.short} is NOT the canonical {preset} benchmark "
        f"({canonical.short}); files that differ: {differ}. Numbers made on it are not "
        "comparable with the docs; please report the machine (CPU, numpy, scipy versions).[/red]"
    )
