"""Writing the results pages' matplotlib figures."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def save_figure(fig: Any, path: Path, dpi: float | None = None) -> Path:
    """Lay ``fig`` out tightly, write it to ``path`` (its folder created) at ``dpi`` (default:
    matplotlib's ``savefig.dpi``) and close it; returns ``path``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, **({} if dpi is None else {"dpi": dpi}))
    plt.close(fig)
    return path


__all__ = ["save_figure"]
