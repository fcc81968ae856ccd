"""Every figure of ``kitecosim`` (matplotlib on the Agg backend), one module per family.

:mod:`~orchestrator.cli.plots.run` a run's time series and path, and the demo's units;
:mod:`~orchestrator.cli.plots.dive` the dive (paper Fig. 6 and 7);
:mod:`~orchestrator.cli.plots.analysis` equilibria and maps (Fig. 4 and 5);
:mod:`~orchestrator.cli.plots.table1` Table 1 beside the paper.
Angles are in degrees here, at the edge. matplotlib loads when a figure is drawn, not
when a verb starts.
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType


def pyplot() -> ModuleType:
    """``matplotlib.pyplot`` on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: object, path: Path, dpi: int) -> Path:
    """Write ``fig`` to the PNG ``path`` at ``dpi`` dots per inch, close it, return ``path``."""
    fig.savefig(path, dpi=dpi)  # type: ignore[attr-defined]
    pyplot().close(fig)
    return path


def finish_figure(fig: object, title: str, path: Path, dpi: int = 130) -> Path:
    """Title ``fig``, lay it out tightly and write it to the PNG ``path`` (see
    :func:`save_figure`)."""
    fig.suptitle(title)  # type: ignore[attr-defined]
    fig.tight_layout()  # type: ignore[attr-defined]
    return save_figure(fig, path, dpi)


def kite_path_axes(ax: object, title: str) -> None:
    """Finish axes that show kite paths in the x-z plane: the ground station, labels
    [m], equal scales, a grid."""
    ax.plot([0], [0], "ks")  # type: ignore[attr-defined]
    ax.set(  # type: ignore[attr-defined]
        xlabel="x [m] (downwind)", ylabel="z [m]", title=title, aspect="equal"
    )
    ax.grid(alpha=0.3)  # type: ignore[attr-defined]
