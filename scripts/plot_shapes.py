"""Draw the ten rigid shapes into docs/shapes.png.

Row 1: outline, convex contact pieces (shaded), low-res keypoints (dots; the body centre where
the count is odd). Row 2: high-res keypoints in an oblique view (z drawn up-right, exaggerated).
Row 3: the insertion plate's convex pieces around the cut-out (insertion shapes only).

    python scripts/plot_shapes.py [--out docs/shapes.png] [--clearance 0.01]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from hepi.tasks.shapes import INSERTION_SHAPES, SHAPES, get_shape  # noqa: E402

OBLIQUE = np.array([0.9, 1.6])  # oblique-view offset per metre of z, exaggerates the 4 cm thickness
PLATE_HALF = 0.2  # m, half size of the plate drawn in row 3
LIM = 0.2  # m, axis half range of every panel
PASTEL = [matplotlib.colors.to_hex(c) for c in plt.get_cmap("Pastel1").colors]
GREYS = ["0.78", "0.86", "0.70", "0.92"]


def _pieces(ax, pieces, shades: list[str]) -> None:
    """Draw convex pieces, cycling through `shades`."""
    for k, p in enumerate(pieces):
        ax.add_patch(Polygon(p, closed=True, facecolor=shades[k % len(shades)], edgecolor="0.45", lw=0.5))


def plot(out: Path, clearance: float) -> None:
    fig, axes = plt.subplots(3, len(SHAPES), figsize=(2.0 * len(SHAPES), 6.4))
    for col, name in enumerate(SHAPES):
        shape = get_shape(name)
        top, mid, bottom = axes[:, col]
        _pieces(top, shape.pieces, PASTEL)
        top.add_patch(Polygon(shape.outline, closed=True, fill=False, edgecolor="k", lw=1.2))
        low = shape.keypoints("low")
        top.plot(low[:, 0], low[:, 1], "o", ms=3.5, color="tab:red")
        top.set_title(f"{name}\n{len(shape.pieces)} pieces, {len(low)} low", fontsize=8)
        high = shape.keypoints("high")
        xy = high[:, :2] + high[:, 2:3] * OBLIQUE
        mid.scatter(xy[:, 0], xy[:, 1], s=0.6, c="0.35", lw=0)
        mid.set_title(f"{len(high)} high-res", fontsize=8)
        if name in INSERTION_SHAPES:
            plate = shape.hole_pieces(clearance, PLATE_HALF)
            _pieces(bottom, plate, GREYS)
            bottom.add_patch(Polygon(shape.outline, closed=True, facecolor="tab:blue", alpha=0.5, lw=0))
            bottom.set_title(f"plate: {len(plate)} pieces", fontsize=8)
        for ax in (top, mid, bottom):
            ax.set_xlim(-LIM, LIM)
            ax.set_ylim(-LIM, LIM)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        if name not in INSERTION_SHAPES:
            bottom.axis("off")
    title = f"HEPi rigid shapes (panels span {2 * LIM:.1f} m; cut-out clearance {clearance * 1000:.0f} mm)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/shapes.png"))
    parser.add_argument("--clearance", type=float, default=0.01, help="cut-out clearance drawn in row 3 (m)")
    args = parser.parse_args()
    plot(args.out, args.clearance)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
