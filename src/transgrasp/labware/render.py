"""Picture of the catalogue: side-by-side meridional sections with the liquid drawn."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from transgrasp.core.errors import InputError
from transgrasp.core.io import atomic_path

__all__ = ["render_catalogue_png"]


def render_catalogue_png(
    path: str | Path, fill: float = 0.5, names: Sequence[str] | None = None, dpi: int = 110
) -> Path:
    """Write a PNG of the vessels as full sections (glass, cavity, liquid at ``fill``), to scale.

    Args:
        path: output ``.png``; written atomically.
        fill: fraction of capacity in [0, 1] drawn as liquid.
        names: catalogue names (default: all).
        dpi: resolution.

    Returns:
        the path written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    from transgrasp.labware.catalogue import catalogue, make_vessel

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise InputError(f"render output must be a .png file, got {path}")
    names = list(catalogue()) if names is None else list(names)
    if not names:
        raise InputError("names is empty; pass at least one catalogue name")
    vessels = [make_vessel(n) for n in names]
    f = vessels[0]._check_fill(fill)
    rows = [vessels[: (len(vessels) + 1) // 2], vessels[(len(vessels) + 1) // 2 :]] if len(vessels) > 6 else [vessels]
    fig, axes = plt.subplots(len(rows), 1, figsize=(16, 4.8 * len(rows)), squeeze=False)
    gap_mm = 14.0
    for ax, row in zip(axes[:, 0], rows):
        x = 0.0
        for v in row:
            R = v.max_outer_radius_m * 1e3
            slot = max(2 * R, 50.0)  # room for the label under narrow vessels
            cx = x + slot / 2
            sec = v.glass_section * 1e3
            for side in (-1.0, 1.0):
                pts = np.stack([cx + side * sec[:, 0], sec[:, 1]], axis=1)
                ax.add_patch(Polygon(pts, closed=True, facecolor="#9ecae1", edgecolor="#2b6c9e", lw=0.8, alpha=0.9))
            if f > 0.0:
                h = v.liquid_height_m(f) * 1e3
                inner = v.inner_profile * 1e3
                keep = inner[:, 1] < h
                r_h = float(v.inner_radius_at(h / 1e3)) * 1e3
                half = np.vstack([inner[keep], [[r_h, h]]])
                full = np.vstack(
                    [np.stack([cx + half[:, 0], half[:, 1]], 1), np.stack([cx - half[::-1, 0], half[::-1, 1]], 1)]
                )
                ax.add_patch(Polygon(full, closed=True, facecolor="#fd8d3c", edgecolor="none", alpha=0.75))
            mp_e = v.mass_properties(0.0)
            mp = v.mass_properties(f)
            ax.plot([cx], [mp.com_m[2] * 1e3], marker="+", color="k", ms=9, mew=1.5)
            ax.plot([cx], [mp_e.com_m[2] * 1e3], marker="x", color="0.4", ms=6)
            kind_label, size_label = v.name.rsplit("_", 1)
            label = (
                f"{kind_label.replace('_', ' ')}\n{size_label} ({v.capacity_m3 * 1e6:.0f} ml)\n"
                f"{v.glass_mass_kg * 1e3:.0f} g empty\n{mp.mass_kg * 1e3:.0f} g at {f:.0%}"
            )
            ax.text(cx, -6.0, label, ha="center", va="top", fontsize=7)
            x += slot + gap_mm
        ax.set_xlim(-gap_mm / 2, x)
        ax.set_ylim(-58, 270)
        ax.set_aspect("equal")
        ax.set_ylabel("height (mm)")
        ax.set_xticks([])
        for s in ("top", "right", "bottom"):
            ax.spines[s].set_visible(False)
    axes[0, 0].set_title(
        f"TransGrasp labware catalogue (sections to scale; liquid at {f:.0%} of capacity; + CoM filled, x CoM empty)",
        fontsize=10,
    )
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format="png")
    plt.close(fig)
    return path
