"""Typed configuration of the scene generator (YAML presets: ``configs/synth_*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CameraEffectsConfig", "RenderConfig", "SceneConfig", "SensorConfig", "SynthConfig"]


@dataclass
class SceneConfig:
    vessel_names: tuple[str, ...] = ()
    """Catalogue names to draw vessels from (empty = the whole ``transgrasp.labware`` catalogue)."""
    fill_range: tuple[float, float] = (0.0, 0.9)
    """Fill fraction of a vessel's capacity, uniform in this range."""
    liquid_weights: dict[str, float] = field(
        default_factory=lambda: {"none": 0.3, "clear": 0.3, "tinted": 0.3, "opaque": 0.1}
    )
    """Relative odds of an empty vessel and of each liquid kind (clear, tinted, opaque)."""
    glass_ior_range: tuple[float, float] = (1.47, 1.52)
    """Glass refractive index (borosilicate 1.47, soda-lime 1.52)."""
    lying_probability: float = 0.15
    """Chance that a clutter vessel lies on its side (then only narrow-necked kinds hold liquid, below their mouth)."""
    clutter_vessels: tuple[int, int] = (3, 8)
    """Number of vessels in a clutter scene, inclusive range."""
    clutter_distractors: tuple[int, int] = (1, 4)
    """Number of opaque distractors in a clutter scene, inclusive range."""
    single_spread_m: float = 0.05
    """Radius of the disc the single vessel is placed in."""
    clutter_spread_m: float = 0.16
    """Radius of the disc clutter objects are placed in (smaller = more occlusion)."""
    settle_seconds: float = 2.0
    """Simulated seconds of MuJoCo settling (0 = keep the analytic poses)."""
    camera_distance_m: tuple[float, float] = (0.35, 0.9)
    """Camera distance from the look-at point."""
    camera_elevation_deg: tuple[float, float] = (25.0, 75.0)
    """Elevation of the camera above the table plane, seen from the look-at point."""
    look_at_height_m: float = 0.04
    """Height of the look-at point above the table."""
    table_textures: tuple[str, ...] = ("plain", "wood", "tiles", "printed", "cloth")
    """Table texture kinds drawn uniformly."""
    table_half_size_m: float = 1.5
    """Half the side of the square table."""
    wall_probability: float = 0.5
    """Chance of a back wall behind the objects."""
    texture_size: int = 256
    """Texture resolution in texels."""
    light_kelvin_range: tuple[float, float] = (3000.0, 7000.0)
    """Colour temperature of the lights."""
    env_scale_range: tuple[float, float] = (0.3, 1.2)
    """Environment radiance multiplier."""
    panel_radiance_range: tuple[float, float] = (2.0, 8.0)
    """Radiance of each ceiling panel."""


@dataclass
class RenderConfig:
    variant: str = "llvm_ad_rgb"
    """Mitsuba variant to try first."""
    fallback_variant: str = "scalar_rgb"
    """Variant used when the first does not run (it is probed with a tiny render)."""
    spp: int = 64
    """Samples per pixel of the RGB pass."""
    max_depth: int = 12
    """Longest light path; glass needs many interfaces (through a filled beaker: 6 in a row)."""
    rr_depth: int = 3
    """Path length after which Russian roulette may end paths (glass keeps throughput, so it rarely does)."""
    firefly_filter: bool = True
    """Replace isolated outlier pixels by their neighbours' median (``imaging.remove_fireflies``)."""
    firefly_ratio: float = 4.0
    """How many times brighter than its neighbourhood's median a pixel must be to count as a firefly."""


@dataclass
class CameraEffectsConfig:
    """Image formation after the renderer, randomised per sample and recorded in meta.json."""

    exposure_ev_range: tuple[float, float] = (-0.7, 0.7)
    """Exposure offset (EV) around auto-exposure."""
    auto_exposure_target: float = 0.18
    """Mean luminance auto-exposure aims for before the offset (linear)."""
    white_balance_range: tuple[float, float] = (0.9, 1.1)
    """Gain range of the red and blue channels relative to green (white-balance error)."""
    shot_noise_range: tuple[float, float] = (0.0, 0.01)
    """Photon noise: std at full scale is sqrt(x) times this (linear units)."""
    read_noise_range: tuple[float, float] = (0.0, 0.006)
    """Read noise std (linear units)."""
    blur_sigma_px_range: tuple[float, float] = (0.0, 0.7)
    """Gaussian blur std in pixels (defocus, lens)."""
    jpeg_quality_range: tuple[int, int] = (70, 98)
    """JPEG quality used to add compression artefacts (the stored PNG is lossless)."""
    jpeg_probability: float = 0.7
    """Chance of applying JPEG artefacts."""


@dataclass
class SensorConfig:
    """RealSense D435-like active-stereo depth (see :mod:`transgrasp.synth.sensor`).

    Defaults were fitted so that 50 clutter scenes reproduce the real D435 glass figures in
    ARCHITECTURE.md (README table); change them together, and re-run the study.
    """

    baseline_m: float = 0.050
    """Stereo baseline of the D435 (50 mm)."""
    focal_px_640: float = 385.0
    """Depth-imager focal length at 640x480 (the IR cameras' ~87° field), pixels."""
    subpixel_std: float = 0.07
    """Disparity noise std (pixels) on well-textured surfaces; sets sigma_z = z^2 sigma_d / (f b)."""
    min_texture: float = 0.012
    """Local contrast (std of log-luminance in a 7x7 window) below which stereo matching fails."""
    glass_drop_base: float = 0.02
    """Baseline drop probability on glass (weak, view-dependent texture of the IR dots)."""
    fresnel_gain: float = 0.3
    """How strongly Fresnel reflectance at the incidence angle adds to the drop probability."""
    grazing_deg: float = 80.0
    """Incidence angle beyond which returns on glass are lost."""
    grazing_width_deg: float = 6.0
    """Softness of the grazing cut-off."""
    correlation_px_640: float = 9.0
    """Spatial correlation length of failures at 640x480 (holes are blobs, not salt)."""
    lr_gain: float = 1.0
    """Drop probability per unit normal change per 640-px pixel (left/right check through curved glass)."""
    lr_max: float = 0.06
    """Cap of the left/right-check drop probability."""
    weak_texture_noise_gain: float = 0.5
    """Extra disparity noise (fraction) on surfaces without scene texture (the projector still adds dots)."""
    capture_variation: float = 0.2
    """Log-std of the per-frame projector/ambient-IR strength (real captures differ frame to frame)."""
    refraction_decorrelation_m: float = 0.12
    """Distance behind the glass over which a see-through return survives the left/right check (1/e)."""
    see_through_weight: float = 0.92
    """Chance a surviving glass return comes from the background seen through the glass."""
    wall_return_std_m: float = 0.003
    """Depth std of the few returns that do land on the glass surface itself."""
    edge_flying_prob: float = 0.5
    """Chance a pixel on a depth edge becomes a flying pixel (mix of both sides)."""
    edge_jump_m: float = 0.03
    """Depth jump that counts as an edge."""
    small_hole_rate: float = 0.001
    """Seeds per pixel of small off-glass holes."""
    max_range_m: float = 3.0
    """Returns beyond this are dropped."""
    min_range_m: float = 0.17
    """D435 minimum range at 640x480."""


@dataclass
class SynthConfig:
    scene: SceneConfig = field(default_factory=SceneConfig)
    """Bench, objects, placement, camera, lights."""
    render: RenderConfig = field(default_factory=RenderConfig)
    """Mitsuba settings."""
    camera: CameraEffectsConfig = field(default_factory=CameraEffectsConfig)
    """Domain randomisation of the RGB image formation."""
    sensor: SensorConfig = field(default_factory=SensorConfig)
    """Raw depth sensor model."""
    depth_scale: float = 1000.0
    """uint16 units per metre in depth PNGs (1000 = millimetres)."""
