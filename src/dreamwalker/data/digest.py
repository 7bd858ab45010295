"""Digests that identify a benchmark: one per split file, and one for the whole benchmark.

A file's digest is the SHA-256 of its decompressed bytes (so a different zlib build, which may
compress the same JSON to other bytes, does not change it). The benchmark's digest is the
SHA-256 of the sorted ``"relative/path digest"`` lines of all its split files, scoring files
included. ``write_benchmark`` records both in ``benchmark.json``; checkpoint cards and results
folders name the benchmark digest they were made on.

The digests of the ``cpu`` and ``test`` presets' benchmarks (seed 0) are committed in
``benchmark_digests.json`` beside this module, and ``dreamwalker episodes`` checks what it wrote
against them (``check_canonical``).
"""

from __future__ import annotations

import gzip
import hashlib
import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

DIGEST_FILE = "benchmark_digests.json"
"""The committed digests, in this package: ``{preset: {"seed", "benchmark", "files"}}``."""
SHORT = 12
"""Characters of a digest shown to people (the full digest is what files record)."""


def file_digest(path: str | Path) -> str:
    """SHA-256 (hex) of the file's bytes, decompressed first if it is gzip."""
    raw = Path(path).read_bytes()
    if raw[:2] == b"\x1f\x8b":
        raw = gzip.decompress(raw)
    return hashlib.sha256(raw).hexdigest()


def split_files(folder: str | Path) -> list[Path]:
    """The benchmark's episode and ground-truth files under ``folder`` (``*.json.gz`` in its
    split and scoring sub-folders), sorted by relative path."""
    root = Path(folder)
    return sorted(
        (p for p in root.rglob("*.json.gz") if not any(part.startswith(".") for part in p.parts)),
        key=lambda p: p.relative_to(root).as_posix(),
    )


def combine(files: dict[str, str]) -> str:
    """The benchmark digest of ``{relative path: file digest}``."""
    lines = "".join(f"{name} {files[name]}\n" for name in sorted(files))
    return hashlib.sha256(lines.encode()).hexdigest()


@dataclass(frozen=True)
class BenchmarkDigest:
    """``benchmark``: the whole benchmark's digest; ``files``: ``{relative path: digest}``."""

    benchmark: str
    files: dict[str, str]

    @property
    def short(self) -> str:
        return self.benchmark[:SHORT]

    def differences(self, other: BenchmarkDigest) -> list[str]:
        """Relative paths whose digests differ (or that only one side has), sorted."""
        names = set(self.files) | set(other.files)
        return sorted(n for n in names if self.files.get(n) != other.files.get(n))


def digest_benchmark(folder: str | Path) -> BenchmarkDigest:
    """Digest every split file under ``folder``."""
    root = Path(folder)
    files = {p.relative_to(root).as_posix(): file_digest(p) for p in split_files(root)}
    if not files:
        raise FileNotFoundError(f"{root}: no benchmark split files (*.json.gz) in it")
    return BenchmarkDigest(combine(files), files)


def recorded_digest(folder: str | Path) -> str | None:
    """The benchmark digest ``benchmark.json`` in ``folder`` records, or ``None`` where the
    folder has no manifest or the manifest predates digests."""
    manifest = Path(folder) / "benchmark.json"
    if not manifest.is_file():
        return None
    value = json.loads(manifest.read_text()).get("digest", {}).get("benchmark")
    return None if value is None else str(value)


def canonical_digests() -> dict[str, dict]:
    """The committed digests, by preset name."""
    text = resources.files("dreamwalker.data").joinpath(DIGEST_FILE).read_text()
    return json.loads(text)


def canonical_digest(preset: str, seed: int) -> BenchmarkDigest | None:
    """The committed digest of ``preset``'s benchmark with ``seed``, if one is committed."""
    entry = canonical_digests().get(preset)
    if entry is None or int(entry["seed"]) != int(seed):
        return None
    return BenchmarkDigest(str(entry["benchmark"]), dict(entry["files"]))


def record_canonical(folder: str | Path, preset: str) -> Path:
    """Make the benchmark in ``folder`` (its ``benchmark.json``) the canonical one of ``preset``
    in the committed digest file of this source tree (for maintainers, after a deliberate
    change to generation); returns the file written."""
    manifest = json.loads((Path(folder) / "benchmark.json").read_text())
    target = Path(__file__).with_name(DIGEST_FILE)
    entries = json.loads(target.read_text()) if target.is_file() else {}
    entries[preset] = {
        "seed": int(manifest["config"]["seed"]),
        "generator_version": manifest.get("generator_version"),
        "benchmark": manifest["digest"]["benchmark"],
        "files": manifest["digest"]["files"],
        "houses": manifest["digest"]["houses"],
    }
    target.write_text(json.dumps(entries, indent=1, sort_keys=True) + "\n")
    return target


def preset_benchmark_digest(preset: str, seed: int) -> str | None:
    """The benchmark digest of ``preset``'s benchmark with ``seed``, where one is committed:
    what a card of a model trained on that preset's houses names as its benchmark."""
    canonical = canonical_digest(preset, seed)
    return None if canonical is None else canonical.benchmark
