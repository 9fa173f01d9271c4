"""Keyframe pictures of a twin trial (MuJoCo's offscreen renderer).

MuJoCo picks its OpenGL backend when it is first imported, so rendering runs in a child
process with ``MUJOCO_GL`` set (EGL first, then OSMesa); when neither works the caller gets
:class:`KeyframeUnavailableError` with a message saying what to install, and trials go on without pictures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from transgrasp.core.errors import TransGraspError

__all__ = ["KeyframeUnavailableError", "keyframe_indices", "main", "render_keyframes"]

KEYFRAMES = (
    ("start", "pre_grasp", 0),
    ("grasped", "close", 1),
    ("lifted", "hold", 1),
    ("transported", "transport", 1),
    ("released", "release", 1),
    ("final", None, 1),
)


class KeyframeUnavailableError(TransGraspError):
    """No OpenGL backend could render (no EGL or OSMesa library)."""


def keyframe_indices(log: Any) -> list[tuple[str, int]]:
    """(label, log row) of the trial's keyframes: start, grasped, lifted, transported, released, final."""
    t = np.asarray(log.times_s)
    out = []
    for label, segment, end in KEYFRAMES:
        if segment is None:
            out.append((label, len(t) - 1))
        elif segment in log.segment_names:
            ts = log.segment_window(segment)[end]
            out.append((label, int(min(np.searchsorted(t, ts), len(t) - 1))))
    return out


def render_keyframes(
    robot: Any, out_dir: str | Path, *, target_id: int | None = None, width: int = 480, height: int = 360
) -> list[Path]:
    """Render the keyframes of ``robot``'s logged trial into ``out_dir`` (PNG per keyframe + a strip).

    The camera follows ``target_id`` (default: the first body).

    Raises:
        KeyframeUnavailableError: no working OpenGL backend (message says what to install).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    frames = keyframe_indices(robot.log)
    obj_ids = robot.body_ids
    with tempfile.TemporaryDirectory() as tmp:
        xml_path = Path(tmp) / "world.xml"
        xml_path.write_text(robot.xml)
        qpos = np.stack([robot.log.qpos[i] for _, i in frames])
        np.save(Path(tmp) / "qpos.npy", qpos)
        spec = {
            "labels": [label for label, _ in frames],
            "width": width,
            "height": height,
            "lookat_body": _lookat(robot, obj_ids, target_id),
            "out": str(out),
        }
        (Path(tmp) / "spec.json").write_text(json.dumps(spec))
        errors = []
        for backend in ("egl", "osmesa"):
            env = {**os.environ, "MUJOCO_GL": backend, "PYOPENGL_PLATFORM": backend}
            proc = subprocess.run(
                [sys.executable, "-m", "transgrasp.sim.render", tmp],
                env=env,
                capture_output=True,
                text=True,
                timeout=300,
            )
            if proc.returncode == 0:
                labels = [label for label, _ in frames]
                return [out / f"{i:02d}_{label}.png" for i, label in enumerate(labels)] + [out / "strip.png"]
            errors.append(f"{backend}: {(proc.stderr or proc.stdout).strip().splitlines()[-1:] or ['failed']}")
    raise KeyframeUnavailableError(
        "no OpenGL backend for MuJoCo's renderer (" + "; ".join(errors) + "); install libegl1 or libosmesa6 "
        "(apt-get install libegl1 libosmesa6) to get keyframe images"
    )


def _lookat(robot: Any, body_ids: list[int], target_id: int | None) -> int:
    if not body_ids:
        return -1
    if target_id is None:
        return int(body_ids[0])
    return int(body_ids[robot.log.body_index(int(target_id))])


def main(argv: list[str] | None = None) -> int:
    """Child-process entry: render ``DIR/world.xml`` at the states in ``DIR/qpos.npy`` per ``DIR/spec.json``."""
    import mujoco

    from transgrasp.core.io import write_rgb

    parser = argparse.ArgumentParser(description="render twin keyframes (internal)")
    parser.add_argument("dir", type=Path)
    args = parser.parse_args(argv)
    spec = json.loads((args.dir / "spec.json").read_text())
    model = mujoco.MjModel.from_xml_path(str(args.dir / "world.xml"))
    data = mujoco.MjData(model)
    qpos = np.load(args.dir / "qpos.npy")
    renderer = mujoco.Renderer(model, int(spec["height"]), int(spec["width"]))
    cam = mujoco.MjvCamera()
    cam.distance, cam.azimuth, cam.elevation = 0.42, 150.0, -20.0
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = [1, 1, 1, 1, 0, 0]  # visual (1) and collision (3) groups: the glass is its convex pieces
    out = Path(spec["out"])
    images = []
    for i, (label, q) in enumerate(zip(spec["labels"], qpos, strict=True)):
        data.qpos[:] = q
        mujoco.mj_forward(model, data)
        body = int(spec["lookat_body"])
        cam.lookat[:] = data.xpos[body] + [0, 0, 0.05] if body >= 0 else [0, 0, 0.1]
        renderer.update_scene(data, cam, opt)
        img = renderer.render()
        write_rgb(out / f"{i:02d}_{label}.png", img)
        images.append(img)
    write_rgb(out / "strip.png", np.concatenate(images, axis=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
