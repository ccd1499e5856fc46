"""Matplotlib without a screen, and PNGs written atomically: shared by every figure module."""
from __future__ import annotations

from pathlib import Path

from fingersim.results.io import atomic_path


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use: matplotlib is slow to load)."""
    # lazy: `import matplotlib.pyplot` costs 0.46 s (measured, 2-core machine); a run that writes
    # no figure (a sweep's runs, `fingersim run --no-figures`) never pays it
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # lazy: as above

    return plt


def save_png(fig, path: str | Path, dpi: int = 130) -> Path:
    """Write ``fig`` to ``path`` atomically and close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight", format="png")
    pyplot().close(fig)
    return path
