"""``dreamwalker train synthesizer``: render the training houses' panoramas, train the scene
synthesizer on pairs and chains of neighbouring viewpoints, score it against the bare
reprojection on val_unseen houses and write the checkpoint with its card.

The run folder keeps the rendered houses (``data/``), the training state (``state.pt``) and the
per-epoch history, so a rerun with the same folder resumes; ``metrics.json`` is written at the
end. The checkpoint goes to ``--weights`` (default ``RUN/synthesizer_PRESET.safetensors``).
"""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Console
from rich.table import Table

from ..config import apply_overrides
from ..config import preset as get_preset
from ..training.house_runs import train_synthesizer_run
from ..training.run_options import RunOptions
from ..training.synthesizer import VARIANTS
from .progress import RichProgress


def synthesizer_table(scores: dict) -> Table:
    """Held-out one-step fidelity per variant."""
    table = Table(title="val_unseen pairs, one step")
    for name in ("variant", "PSNR (dB)", "SSIM", "depth error (m)", "semantic mIoU"):
        table.add_column(name)
    for variant in VARIANTS:
        s = scores[variant]
        table.add_row(
            variant,
            f"{s['psnr_db']:.2f}",
            f"{s['ssim']:.3f}",
            f"{s['depth_error_m']:.3f}",
            f"{s['miou']:.3f}",
        )
    return table


def run_train_synthesizer(
    preset: str, options: RunOptions, assignments: Sequence[str] = ()
) -> dict:
    """Train the preset's scene synthesizer (its config with every ``"field=value"`` of
    ``assignments`` applied, e.g. ``synthesizer.model.image_channels=8,16,32,48`` or
    ``synthesizer.optim.epochs=2``); returns the held-out one-step scores."""
    console = Console()
    config = apply_overrides(get_preset(preset), assignments)
    run = train_synthesizer_run(config, options, RichProgress(console))
    scores = run.metrics["val_unseen_one_step"]
    console.print(synthesizer_table(scores))
    console.print(f"wrote {run.weights} in {run.seconds / 60:.1f} min")
    return scores
