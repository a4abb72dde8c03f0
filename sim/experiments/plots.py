"""Matplotlib for the experiments' figures: a headless backend, one style, the world drawn once."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ...outputs import Output


def figure(ncols: int = 1, nrows: int = 1, width: float = 5.0, height: float = 4.5) -> tuple[Any, Any]:
    import matplotlib

    matplotlib.use("Agg")  # files only: no display
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, figsize=(width * ncols, height * nrows), squeeze=False)
    return fig, axes.ravel() if nrows * ncols > 1 else axes[0, 0]


def save(fig: Any, path: Path, title: str) -> None:
    import matplotlib.pyplot as plt

    fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    with Output(path) as out:  # written whole or not at all
        try:
            fig.savefig(out.temp, dpi=110, format=Path(path).suffix[1:] or "png")
        except OSError as e:
            raise out.error(e) from None
        finally:
            plt.close(fig)
        out.commit()


def world(ax: Any, arena: Any = None, lights: Any = (), obstacles: Any = ()) -> None:
    """The arena's walls, lit disks (orange, as the paper's Figure 2) and obstacles, metres."""
    from matplotlib.patches import Circle, Rectangle

    if arena is not None:
        x0, y0, x1, y1 = arena
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="black", linewidth=1))
    for light in lights:
        _, x, y, r, *_ = light
        ax.add_patch(Circle((x, y), r, color="orange", alpha=0.35, linewidth=0))
    for ob in obstacles:
        if len(ob) == 3:
            ax.add_patch(Circle(ob[:2], ob[2], color="grey"))
        else:
            ax.add_patch(Rectangle(ob[:2], ob[2] - ob[0], ob[3] - ob[1], color="grey"))
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
