"""Typed configuration of the scene generator (YAML presets: ``configs/synth_*.yaml``)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["CameraEffectsConfig", "LabConfig", "RenderConfig", "SceneConfig", "SensorConfig", "SynthConfig",
           "validate_config"]


@dataclass
class LabConfig:
    """The lab look: a finite bench of lab materials, the room behind it, windows (:mod:`transgrasp.synth.room`).

    Drawn from each scene's seeded generator like everything else. Ranges are broad on purpose:
    they aim at lab benches in general (grey/white laminate, dark epoxy resin, brushed steel,
    wood) and at what a robot-mounted camera sees past them, not at any one real capture.
    """

    enabled: bool = True
    """Lab bench and room (False: the large textured table and optional wall of the earlier generator)."""
    bench_materials: dict[str, float] = field(
        default_factory=lambda: {"laminate": 0.35, "white": 0.2, "epoxy": 0.15, "steel": 0.15, "wood": 0.15}
    )
    """Relative odds of each bench surface kind (laminate, white, epoxy, steel, wood)."""
    laminate_albedo_range: tuple[float, float] = (0.35, 0.75)
    """sRGB grey level of a laminate bench (light to mid grey); each channel gets a small tint on top."""
    white_albedo_range: tuple[float, float] = (0.75, 0.93)
    """sRGB level of a white bench top."""
    epoxy_albedo_range: tuple[float, float] = (0.03, 0.18)
    """sRGB level of a (dark) epoxy-resin bench top."""
    steel_albedo_range: tuple[float, float] = (0.55, 0.85)
    """Reflectance of brushed stainless steel (metallic BSDF, streaked texture)."""
    matte_alpha_range: tuple[float, float] = (0.08, 0.5)
    """GGX roughness (alpha) of laminate, white and wood tops."""
    epoxy_alpha_range: tuple[float, float] = (0.01, 0.12)
    """GGX roughness of epoxy resin (glossy)."""
    steel_alpha_range: tuple[float, float] = (0.03, 0.3)
    """GGX roughness of brushed steel."""
    texels_per_m_range: tuple[float, float] = (150.0, 600.0)
    """Texture density on the bench, texels per metre (sets how fine the grain and streaks look)."""
    bench_edge_share: float = 0.5
    """Share of scenes whose bench's far edge is placed inside the view (then the room shows behind it)."""
    bench_edge_margin_m: float = 0.1
    """Least distance between the far edge and the objects' placement disc."""
    bench_width_m: tuple[float, float] = (1.2, 2.6)
    """Width of the bench across the view direction."""
    bench_height_m: tuple[float, float] = (0.72, 0.95)
    """Height of the bench top above the floor."""
    bench_thickness_m: tuple[float, float] = (0.02, 0.05)
    """Thickness of the bench top slab (its front face shows at the edge)."""
    wall_distance_m: tuple[float, float] = (1.5, 4.5)
    """Horizontal distance of the room's back wall beyond the bench's far edge."""
    room_objects: tuple[int, int] = (2, 7)
    """Number of room objects (shelves, cabinets, chairs, people, boxes) between bench and wall, inclusive."""
    room_object_distance_m: tuple[float, float] = (1.0, 4.0)
    """Horizontal distance of room objects from the camera."""
    windows: tuple[int, int] = (0, 2)
    """Number of bright windows in the back wall (emissive panels facing the bench), inclusive."""
    window_radiance_range: tuple[float, float] = (4.0, 20.0)
    """Radiance of a window (daylight: brighter than the ceiling panels)."""
    env_window_probability: float = 0.7
    """Chance of bright window-like bands near the horizon of the environment map."""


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
    plastic_probability: float = 0.35
    """Chance that a vessel is clear plastic (PMMA, PC, PS, PET) instead of glass."""
    plastic_ior_range: tuple[float, float] = (1.49, 1.59)
    """Refractive index of clear plastic vessels (PMMA 1.49 ... polystyrene/polycarbonate 1.59)."""
    plastic_haze_range: tuple[float, float] = (0.0, 0.03)
    """GGX roughness (alpha) of a plastic vessel's surface: slight haze (glass stays smooth)."""
    base_probability: float = 0.35
    """Chance of a coloured opaque ring at a vessel's foot (beakers, cylinders, bottles, flasks)."""
    base_height_m: tuple[float, float] = (0.005, 0.025)
    """Height of that foot ring."""
    cap_probability: float = 0.5
    """Chance of a coloured cap on a vessel that takes one (bottles, volumetric flasks, test tubes)."""
    graduation_probability: float = 0.4
    """Chance of printed graduation marks on a beaker, cylinder or bottle."""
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
    camera_distance_m: tuple[float, float] = (0.35, 1.0)
    """Camera distance from the look-at point."""
    camera_elevation_deg: tuple[float, float] = (20.0, 75.0)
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
    lab: LabConfig = field(default_factory=LabConfig)
    """Lab bench, the room behind it and its windows."""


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
    caustics: bool = False
    """Trace light through glass physically (shadow rays stop at glass; focused light on the bench, but a
    salt-and-pepper speckle on and around every vessel at practical spp). False: shadow rays pass glass with
    its Fresnel transmittance and caustic paths are not counted (smooth glass shadows); JIT variants only."""
    backdrop_indirect: bool = False
    """Let paths bounce on in the room behind the bench after a non-specular bounce (complete, but about twice the
    render time of a one-vessel scene). False: the room is seen directly and through glass, lit by the lights and
    windows, but its light bounced onto the bench is left out; JIT variants only."""
    glass_denoise_strength: float = 0.0
    """Non-local-means strength (``h`` of ``cv2.fastNlMeansDenoisingColored``, 8-bit units) applied only on and
    around transparent objects, so path-tracing speckle on glass is not a cue; 0 = off."""
    glass_denoise_margin_px: float = 12.0
    """How far around the transparent objects (pixels at 640 px width, scaled with the image) the denoiser reaches:
    the speckle of light focused through glass lands on the bench beside it."""


@dataclass
class CameraEffectsConfig:
    """Image formation after the renderer, randomised per sample and recorded in meta.json."""

    exposure_ev_range: tuple[float, float] = (-0.7, 0.7)
    """Exposure offset (EV) around auto-exposure."""
    auto_exposure_target: float = 0.18
    """Mean luminance auto-exposure aims for before the offset (linear)."""
    white_balance_range: tuple[float, float] = (0.85, 1.15)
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
    saturation_range: tuple[float, float] = (0.75, 1.1)
    """Colour saturation factor (1 = as rendered; below 1 the washed-out colours of small cameras)."""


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


def _check_range(where: str, r: tuple[float, float], lo: float | None = None, hi: float | None = None) -> None:
    from transgrasp.core.errors import InputError

    if len(r) != 2 or not r[0] <= r[1]:
        raise InputError(f"config {where}: need [low, high] with low <= high, got {list(r)}")
    if lo is not None and r[0] < lo:
        raise InputError(f"config {where}: values must be >= {lo}, got {list(r)}")
    if hi is not None and r[1] > hi:
        raise InputError(f"config {where}: values must be <= {hi}, got {list(r)}")


def _check_share(where: str, p: float) -> None:
    from transgrasp.core.errors import InputError

    if not 0.0 <= p <= 1.0:
        raise InputError(f"config {where}: a probability in [0, 1], got {p}")


def validate_config(cfg: SynthConfig) -> None:
    """Raise :class:`~transgrasp.core.errors.InputError` for ranges and odds that cannot be drawn from.

    Checks the scene, lab and camera-effect options (each range ``[low, high]`` with ``low <= high``
    within its physical bounds, each probability in [0, 1], each weight table with a positive weight).
    """
    from transgrasp.core.errors import InputError

    s, lab, cam = cfg.scene, cfg.scene.lab, cfg.camera
    _check_range("scene.glass_ior_range", s.glass_ior_range, 1.0, 3.0)
    _check_range("scene.plastic_ior_range", s.plastic_ior_range, 1.0, 3.0)
    _check_range("scene.plastic_haze_range", s.plastic_haze_range, 0.0, 1.0)
    _check_range("scene.base_height_m", s.base_height_m, 0.0, 0.2)
    _check_range("scene.camera_distance_m", s.camera_distance_m, 0.05, 10.0)
    _check_range("scene.camera_elevation_deg", s.camera_elevation_deg, 0.0, 90.0)
    _check_range("scene.fill_range", s.fill_range, 0.0, 1.0)
    for name in ("plastic_probability", "base_probability", "cap_probability", "graduation_probability",
                 "lying_probability", "wall_probability"):
        _check_share(f"scene.{name}", getattr(s, name))
    for name in ("laminate_albedo_range", "white_albedo_range", "epoxy_albedo_range", "steel_albedo_range"):
        _check_range(f"scene.lab.{name}", getattr(lab, name), 0.0, 1.0)
    for name in ("matte_alpha_range", "epoxy_alpha_range", "steel_alpha_range"):
        _check_range(f"scene.lab.{name}", getattr(lab, name), 0.0, 1.0)
    for name in ("texels_per_m_range", "bench_width_m", "bench_height_m", "bench_thickness_m", "wall_distance_m",
                 "room_object_distance_m", "window_radiance_range"):
        _check_range(f"scene.lab.{name}", getattr(lab, name), 0.0)
    for name in ("room_objects", "windows"):
        _check_range(f"scene.lab.{name}", getattr(lab, name), 0)
    _check_share("scene.lab.bench_edge_share", lab.bench_edge_share)
    _check_share("scene.lab.env_window_probability", lab.env_window_probability)
    if lab.bench_edge_margin_m < 0:
        raise InputError(f"config scene.lab.bench_edge_margin_m: must be >= 0, got {lab.bench_edge_margin_m}")
    known = ("laminate", "white", "epoxy", "steel", "wood")
    bad = sorted(set(lab.bench_materials) - set(known))
    if bad or any(w < 0 for w in lab.bench_materials.values()) or not sum(lab.bench_materials.values()) > 0:
        raise InputError(f"config scene.lab.bench_materials: weights >= 0 over {list(known)} with a positive sum, "
                         f"got {lab.bench_materials}")
    _check_range("camera.saturation_range", cam.saturation_range, 0.0, 3.0)
    _check_range("camera.white_balance_range", cam.white_balance_range, 0.0)
    if cfg.render.glass_denoise_margin_px < 0:
        raise InputError(f"config render.glass_denoise_margin_px: must be >= 0, got "
                         f"{cfg.render.glass_denoise_margin_px}")
    if cfg.render.glass_denoise_strength < 0:
        raise InputError(f"config render.glass_denoise_strength: must be >= 0, got {cfg.render.glass_denoise_strength}")
