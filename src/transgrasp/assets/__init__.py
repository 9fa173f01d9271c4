"""Files shipped inside the package: the small CPU-trained network weights.

Each model is a folder with ``model.safetensors`` and the ``config.yaml`` it was trained with;
``weights/README.md`` says how each was trained and what it scores.
"""

from pathlib import Path

__all__ = ["DEPTH_LITE", "DET_LITE", "WEIGHTS_DIR", "shipped"]

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
DET_LITE = WEIGHTS_DIR / "det_lite"
"""TransGraspNet-Det lite (ResNet-18 + FPN, E-CBAM, Edge Branch)."""
DEPTH_LITE = WEIGHTS_DIR / "depth_lite"
"""TransGraspNet-Depth lite (dual branch + EGAG, MGR loss)."""


def shipped(folder: Path) -> bool:
    """Whether a shipped model folder holds its weights."""
    return (folder / "model.safetensors").is_file()
