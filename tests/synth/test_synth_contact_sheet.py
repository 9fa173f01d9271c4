"""scripts/contact_sheet_synth_real.py: a labelled sheet of real frames above synthetic ones, under its size limit."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np

from transgrasp.core.io import cv2

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "contact_sheet_synth_real.py"


def _script():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("contact_sheet_synth_real", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_sheet_has_the_real_row_above_the_synthetic_rows(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    real = tmp_path / "real"
    (real / "rgb").mkdir(parents=True)
    lines = []
    for i in range(5):
        cv2().imwrite(str(real / "rgb" / f"{i:06d}.png"), np.full((72, 128, 3), 40 * i, np.uint8))
        lines.append(f"{i} depth/{i:06d}.png{i} rgb/{i:06d}.png")
    (real / "associations.txt").write_text("\n".join(lines) + "\n")
    synth = tmp_path / "synth"
    for k in range(3):
        d = synth / f"s7_{k:06d}"
        d.mkdir(parents=True)
        smooth = np.linspace(0, 200, 80)[None, :, None] + rng.integers(0, 8, (60, 80, 3))
        cv2().imwrite(str(d / "rgb.png"), smooth.astype(np.uint8))
        (d / "meta.json").write_text(json.dumps({"scenario": "single", "randomisation": {"scene": {
            "bench": {"material": "steel", "edge_in_view": True}}}}))
    out = tmp_path / "sheet.png"
    assert _script().main(["--synthetic", str(synth), "--real", str(real), "--frames", "0", "4", "--samples", "3",
                           "--columns", "2", "--width", "200", "--max-bytes", "20000", "--out", str(out)]) == 0
    img = cv2().imread(str(out), cv2().IMREAD_COLOR)
    assert img.shape[1] == 200 and out.stat().st_size <= 20000
    # banner, one real row (100 px tiles of 128x72 -> 56 px), banner, two synthetic rows (75 px)
    assert img.shape[0] == 30 + 56 + 30 + 2 * 75
    assert abs(int(img[30 + 28, 150, 0]) - 160) <= 2  # the second real tile is frame 4 (grey 160)
