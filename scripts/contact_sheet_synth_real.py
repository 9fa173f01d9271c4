"""Contact sheet: a row of real Tracebot D435 frames above rows of synthetic renders, labelled (a PNG for the docs).

    transgrasp synth --out /tmp/sheet_single --scenario single --scenes 4 --resolution 320x240 --seed 7
    transgrasp synth --out /tmp/sheet_clutter --scenario clutter --scenes 4 --resolution 320x240 --seed 7
    python scripts/contact_sheet_synth_real.py --synthetic /tmp/sheet_single /tmp/sheet_clutter \
        --real /work/shared/real/tracebot_d435/scenes/001 --out docs/synthetic_vs_real.png

The synthetic folder is a ``transgrasp synth`` dataset (``<sample_id>/rgb.png`` + ``meta.json``); the real one a
Tracebot scene folder (``associations.txt`` + ``rgb/``). The real frames are for looking only: nothing here feeds
the generator. The sheet is written as a full-colour PNG, or with an adaptive 256-colour palette when that is
needed to stay under ``--max-bytes``.
"""

from __future__ import annotations

import argparse
import io
import json
import re
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def _cv2():  # type: ignore[no-untyped-def]  # OpenCV has no stubs
    import cv2

    return cv2


def real_frames(folder: Path, indices: list[int]) -> list[tuple[str, np.ndarray]]:
    """``(label, RGB uint8)`` of the frames at ``indices`` (0-based lines) of ``folder/associations.txt``."""
    lines = (folder / "associations.txt").read_text().splitlines()
    out = []
    for i in indices:
        if not 0 <= i < len(lines):
            raise SystemExit(f"frame index {i} is outside associations.txt ({len(lines)} lines)")
        match = re.search(r"rgb/\S+?\.png", lines[i])
        if match is None:
            raise SystemExit(f"associations.txt line {i + 1} names no rgb/*.png: {lines[i]!r}")
        img = _cv2().imread(str(folder / match.group(0)), _cv2().IMREAD_COLOR)
        if img is None:
            raise SystemExit(f"cannot read {folder / match.group(0)}")
        out.append((f"real {Path(match.group(0)).stem}", img[..., ::-1]))
    return out


def synthetic_frames(folders: list[Path], count: int) -> list[tuple[str, np.ndarray]]:
    """``(label, RGB uint8)`` of ``count`` samples: the first ``count / len(folders)`` (by id) of each folder."""
    per = -(-count // len(folders))
    samples: list[Path] = []
    for folder in folders:
        found = sorted(p for p in folder.iterdir() if (p / "rgb.png").is_file())[:per]
        if len(found) < per:
            raise SystemExit(f"{folder} holds {len(found)} samples with rgb.png, {per} needed")
        samples += found
    samples = samples[:count]
    out = []
    for p in samples:
        img = _cv2().imread(str(p / "rgb.png"), _cv2().IMREAD_COLOR)
        label = p.name
        meta_path = p / "meta.json"
        if meta_path.is_file():
            meta = json.loads(meta_path.read_text())
            label += f" {meta.get('scenario', '')}"
            bench = meta.get("randomisation", {}).get("scene", {}).get("bench")
            if bench:
                label += f" {bench['material']}" + (" edge" if bench.get("edge_in_view") else "")
        out.append((label, img[..., ::-1]))
    return out


def _tile(img: np.ndarray, width: int, label: str) -> np.ndarray:
    cv2 = _cv2()
    h = round(img.shape[0] * width / img.shape[1])
    tile = cv2.resize(img, (width, h), interpolation=cv2.INTER_AREA)
    tile = np.ascontiguousarray(tile)
    cv2.rectangle(tile, (0, 0), (min(width - 1, 9 * len(label) + 8), 20), (0, 0, 0), -1)
    cv2.putText(tile, label, (4, 15), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return tile


def _banner(text: str, width: int) -> np.ndarray:
    cv2 = _cv2()
    bar = np.full((30, width, 3), 235, np.uint8)
    cv2.putText(bar, text, (8, 21), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (20, 20, 20), 1, cv2.LINE_AA)
    return bar


def contact_sheet(real: list[tuple[str, np.ndarray]], synth: list[tuple[str, np.ndarray]], *, width: int,
                  columns: int, real_title: str, synth_title: str) -> np.ndarray:
    """The sheet as an RGB uint8 array: a banner and a row of real frames, a banner and rows of synthetic ones."""
    tw = width // columns

    def rows(frames: list[tuple[str, np.ndarray]]) -> list[np.ndarray]:
        tiles = [_tile(img, tw, label) for label, img in frames]
        out = []
        for r in range(0, len(tiles), columns):
            row = tiles[r : r + columns]
            h = max(t.shape[0] for t in row)
            row = [np.pad(t, ((0, h - t.shape[0]), (0, 0), (0, 0))) for t in row]
            row += [np.zeros((h, tw, 3), np.uint8)] * (columns - len(row))
            out.append(np.hstack(row))
        return out

    parts = [_banner(real_title, tw * columns), *rows(real), _banner(synth_title, tw * columns), *rows(synth)]
    return np.vstack(parts)


def write_png(sheet: np.ndarray, path: Path, max_bytes: int) -> int:
    """Write ``sheet`` as PNG, palette-quantised (256, 128, 64 colours) when full colour exceeds ``max_bytes``.

    Returns the size in bytes; exits with a message when not even 64 colours fit.
    """
    from PIL import Image

    image = Image.fromarray(sheet)
    buf = io.BytesIO()
    image.save(buf, format="PNG", optimize=True)
    for colours in (256, 128, 64):
        if buf.tell() <= max_bytes:
            break
        buf = io.BytesIO()
        image.quantize(colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
            buf, format="PNG", optimize=True)
    if buf.tell() > max_bytes:
        raise SystemExit(f"the sheet takes {buf.tell()} bytes even with 64 colours, over --max-bytes {max_bytes}; "
                         "lower --width or raise --max-bytes")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(buf.getvalue())
    return buf.tell()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--synthetic", type=Path, nargs="+", required=True,
                   help="synthetic dataset folder(s) (transgrasp synth --out); samples are taken evenly from each")
    p.add_argument("--real", type=Path, default=Path("/work/shared/real/tracebot_d435/scenes/001"),
                   help="real Tracebot scene folder with associations.txt and rgb/ (default: scene 001)")
    p.add_argument("--frames", type=int, nargs="+", default=[0, 8, 16, 24],
                   help="0-based lines of associations.txt to show (default 0 8 16 24)")
    p.add_argument("--samples", type=int, default=8, help="synthetic samples to show, first by id (default 8)")
    p.add_argument("--columns", type=int, default=4, help="tiles per row (default 4)")
    p.add_argument("--width", type=int, default=1600, help="sheet width in pixels (default 1600)")
    p.add_argument("--max-bytes", type=int, default=1_500_000, help="size limit of the PNG (default 1.5 MB)")
    p.add_argument("--synth-title", default="synthetic (transgrasp synth, lab look)",
                   help="banner above the synthetic rows")
    p.add_argument("--out", type=Path, default=ROOT / "docs" / "synthetic_vs_real.png", help="PNG to write")
    args = p.parse_args(argv)
    real = real_frames(args.real, list(args.frames))
    synth = synthetic_frames(list(args.synthetic), args.samples)
    title = f"real: Tracebot RealSense D435, {args.real.name} (evaluation frames, for looking only)"
    sheet = contact_sheet(real, synth, width=args.width, columns=args.columns, real_title=title,
                          synth_title=args.synth_title)
    size = write_png(sheet, args.out, args.max_bytes)
    print(f"wrote {args.out} ({sheet.shape[1]}x{sheet.shape[0]}, {size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
