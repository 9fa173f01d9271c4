"""What surrounds the objects: the table, maybe a back wall (object id 0), and the room's lighting.

Convention
----------
World frame: table top z = 0, +z up, metres; the environment map's zenith is world +z.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from transgrasp.core.transform import RigidTransform
from transgrasp.synth.config import SceneConfig
from transgrasp.synth.materials import coated
from transgrasp.synth.render import Lighting, RenderPiece
from transgrasp.synth.textures import make_texture

__all__ = ["sample_lighting", "world_pieces"]


def _quad(corners: np.ndarray, uv_repeat: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0, 0], [uv_repeat[0], 0], [uv_repeat[0], uv_repeat[1]], [0, uv_repeat[1]]], dtype=np.float64)
    return corners, faces, uv


def _surface_bsdf(rng: np.random.Generator, kind: str, size: int) -> dict[str, Any]:
    tex = make_texture(kind, rng, size)
    if kind == "cloth":
        return {"type": "diffuse", "reflectance": {"texture": tex}}
    return coated({"texture": tex}, float(rng.uniform(0.08, 0.5)))


def world_pieces(rng: np.random.Generator, cfg: SceneConfig, T_world_cam: RigidTransform, target: np.ndarray
                 ) -> tuple[list[RenderPiece], dict[str, Any]]:
    """Table (and maybe a back wall behind the objects as seen from the camera), id 0."""
    kinds = list(cfg.table_textures)
    table_kind = kinds[int(rng.integers(len(kinds)))]
    half = cfg.table_half_size_m
    repeat = float(rng.uniform(1.0, 4.0)) * half
    corners = np.array([[-half, -half, 0.0], [half, -half, 0.0], [half, half, 0.0], [-half, half, 0.0]])
    v, f, uv = _quad(corners, (repeat, repeat))
    pieces = [RenderPiece("table", 0, v, f, _surface_bsdf(rng, table_kind, cfg.texture_size), uv=uv)]
    record: dict[str, Any] = {"table_texture": table_kind, "table_texture_repeats": repeat, "wall": None}
    if rng.random() < cfg.wall_probability:
        view = target - T_world_cam.translation
        d = np.array([view[0], view[1], 0.0])
        d /= max(np.linalg.norm(d), 1e-9)
        dist = float(rng.uniform(0.3, 0.7))
        centre = target[:2] + d[:2] * dist
        side = np.array([-d[1], d[0], 0.0]) * half
        base = np.array([centre[0], centre[1], 0.0])
        height = 1.2
        corners = np.array([base - side, base + side, base + side + [0, 0, height], base - side + [0, 0, height]])
        normal = np.cross(corners[1] - corners[0], corners[3] - corners[0])
        if normal @ (T_world_cam.translation - base) < 0:  # BSDFs are one-sided: face the camera
            corners = corners[[1, 0, 3, 2]]
        wall_kind = ("plain", "printed", "tiles")[int(rng.integers(3))]
        v, f, uv = _quad(corners, (2.0 * half / 0.5, height / 0.5))
        pieces.append(RenderPiece("wall", 0, v, f, _surface_bsdf(rng, wall_kind, cfg.texture_size), uv=uv))
        record["wall"] = {"texture": wall_kind, "distance_m": dist}
    return pieces, record


def _blackbody_rgb(kelvin: float) -> np.ndarray:
    """Approximate linear-RGB colour of a light at a colour temperature (Tanner Helland's fit), max 1."""
    t = kelvin / 100.0
    r = 255.0 if t <= 66 else 329.698727446 * (t - 60) ** -0.1332047592
    g = 99.4708025861 * np.log(t) - 161.1195681661 if t <= 66 else 288.1221695283 * (t - 60) ** -0.0755148492
    b = 255.0 if t >= 66 else (0.0 if t <= 19 else 138.5177312231 * np.log(t - 10) - 305.0447927307)
    srgb = np.clip(np.array([r, g, b]) / 255.0, 0, 1)
    lin = np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)
    return lin / lin.max()


def sample_lighting(rng: np.random.Generator, cfg: SceneConfig, target: np.ndarray,
                    windows: list[tuple[np.ndarray, tuple[float, float], np.ndarray]] | None = None
                    ) -> tuple[Lighting, dict[str, Any]]:
    """A room environment (bright ceiling, lamp strips, darker floor) plus 1–2 large ceiling panels.

    Large panels (0.4–1.2 m) keep fireflies down; the environment gives the glass something
    to refract and reflect everywhere. ``windows``: window panels of the lab room
    (:func:`transgrasp.synth.room.lab_world_pieces`), appended to the panels; with them the
    environment may also get bright window bands near its horizon
    (:attr:`~transgrasp.synth.config.LabConfig.env_window_probability`).
    """
    h, w = 32, 64
    theta = (np.arange(h) + 0.5) / h * np.pi  # 0 = zenith (world +z after the envmap rotation)
    kelvin_env = float(rng.uniform(*cfg.light_kelvin_range))
    tint = _blackbody_rgb(kelvin_env)
    sky = (0.25 + 0.75 * np.clip(np.cos(theta), 0, 1))[:, None, None] * np.ones((1, w, 3))
    sky[theta > np.pi / 2] *= 0.15
    for _ in range(int(rng.integers(2, 6))):  # lamp strips and windows on the ceiling/walls
        r0, c0 = int(rng.integers(0, h // 2)), int(rng.integers(0, w))
        sky[r0 : r0 + int(rng.integers(1, 4)), c0 : c0 + int(rng.integers(2, 10))] += rng.uniform(2, 8)
    env_windows = 0
    if windows is not None and rng.random() < cfg.lab.env_window_probability:
        env_windows = int(rng.integers(1, 4))
        for _ in range(env_windows):  # daylight windows around the horizon (seen past the room, reflected in glass)
            r0, c0 = int(rng.integers(h // 2 - 6, h // 2 - 1)), int(rng.integers(0, w))
            sky[r0 : r0 + int(rng.integers(2, 5)), c0 : c0 + int(rng.integers(3, 9))] += rng.uniform(4, 12)
    env = (sky * tint).astype(np.float32)
    env_scale = float(rng.uniform(*cfg.env_scale_range))
    panels = []
    record_panels = []
    for _ in range(int(rng.integers(1, 3))):
        size = rng.uniform(0.4, 1.2, 2)
        height = rng.uniform(0.9, 1.8)
        off = rng.uniform(-0.8, 0.8, 2)
        kelvin = float(rng.uniform(*cfg.light_kelvin_range))
        power = float(rng.uniform(*cfg.panel_radiance_range))
        T = np.eye(4)
        T[:3, 3] = [target[0] + off[0], target[1] + off[1], height]
        panels.append((T, (float(size[0] / 2), float(size[1] / 2)), _blackbody_rgb(kelvin) * power))
        record_panels.append({"centre_m": T[:3, 3].tolist(), "size_m": size.tolist(), "kelvin": kelvin,
                              "radiance": power})
    record: dict[str, Any] = {"env_kelvin": kelvin_env, "env_scale": env_scale, "panels": record_panels}
    if windows is not None:
        panels.extend(windows)
        record["window_panels"] = len(windows)
        record["env_windows"] = env_windows
    return Lighting(env, env_scale, panels), record
