"""Path tracer for glass and liquids in the JIT variants, and the render loop that drives it.

Why not Mitsuba's ``path``/``volpath``
--------------------------------------
Three costs of the built-in integrators on our scenes, measured on a 9-object clutter scene at
320x240 and 64 spp (benchmarks/bench_synth.py):

- Coloured liquids need ``volpath`` with an absorbing medium. Its delta tracking kills a path
  with the probability of absorption and picks one colour channel per path, so tinted liquid
  is noisy in brightness and colour, and the kernel is larger and ~25 % slower than ``path``.
  Here the absorption is analytic: a path segment that ends on the inside of a liquid
  interface (the geometric normal points along the ray) is weighted by Beer–Lambert
  ``exp(-sigma_a * t)`` over its length ``t`` (between the two surface points). The liquid
  meshes are closed and their normals point out of the liquid
  (:func:`transgrasp.synth.vessels.vessel_pieces`), so that is exactly the length travelled inside.
- Mitsuba's ``dielectric`` stores its IOR as a compile-time constant, so every scene (a new
  random IOR per vessel) compiled a new megakernel (~0.8 s). Here every smooth dielectric
  interface is handled in the integrator with its relative IOR read from a per-shape table
  (a kernel input), and the shapes carry one shared placeholder BSDF: the kernel does not
  change from scene to scene and comes from Dr.Jit's kernel cache.
- The film: several samples per pixel accumulate by parallel scatter-add, whose order can
  vary between runs. Here samples of a pixel are consecutive lanes and are summed with
  ``dr.block_sum`` (a fixed, sequential order), so the same seed gives the same bytes for
  any thread count and any ``spp``.

Everything else follows the standard unidirectional path tracer (as Mitsuba's ``path``): emitter
sampling at non-delta surfaces with power-heuristic MIS against BSDF sampling, Russian roulette
after ``rr_depth`` bounces on the throughput times the squared relative IOR.

Shadows through glass (no caustics)
-----------------------------------
A shadow ray that meets a dielectric interface passes it with ``1 - F`` (and the Beer–Lambert factor of a
liquid it crosses) instead of being blocked, as a renderer with "caustics off" does; in exchange, a path
that leaves a non-specular surface, crosses an interface and then reaches an emitter adds nothing (that
light is the emitter sample's). Without this the bench seen through a vessel and the bench beside it are
lit only by BSDF paths that happen to escape through the glass to a light: a salt-and-pepper speckle at
any practical spp that marks every vessel (a cue a network would learn). The cost: straight-line shadows
of glass without the focused caustic light, and at most ``SHADOW_HOPS`` intersections per emitter sample.

Hazy interfaces (clear plastics) carry a small GGX roughness ``alpha`` in a third table: the
interface then reflects or refracts about a microfacet normal drawn from the GGX distribution
(``tan^2 theta_m = alpha^2 u / (1 - u)``), with the path weight of the smooth case (the shadowing
factor, within a few per cent of 1 at the small roughness of a haze, is left out). ``alpha = 0``
gives the normal itself, exactly the smooth interface.

Dielectric interface convention (as Mitsuba's ``dielectric``): ``eta = int_ior / ext_ior``, the
interior is the side the surface normal points away from. Refraction scales radiance by
``eta_ti^2`` (solid-angle compression), reflection is chosen with the Fresnel reflectance.
"""

from __future__ import annotations

from typing import Any

import drjit as _dr  # this module is imported only once a Mitsuba variant is set (by the renderer)
import mitsuba as _mi
import numpy as np

# Mitsuba's array types depend on the variant chosen at run time; the stubs know only one of them.
dr: Any = _dr
mi: Any = _mi

__all__ = ["interface_tables", "render_radiance", "shape_registry_id"]

#: Most path lanes traced in one kernel launch; more samples per pixel are split into passes
#: (bounds the memory of the per-sample radiance, 12 bytes a lane).
MAX_LANES = 1 << 23


def shape_registry_id(shape: Any) -> int:
    """Dr.Jit registry id of a Mitsuba shape: what ``reinterpret_array(UInt32, si.shape)`` gives in a kernel."""
    return int(dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape))[0])


def interface_tables(scene: Any, interfaces: dict[str, tuple[float, np.ndarray, float]]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-shape lookup tables indexed by registry id.

    Args:
        scene: the Mitsuba scene.
        interfaces: shape id -> ``(eta, sigma_a_per_m (3,), alpha)`` for the dielectric
            interfaces; ``eta = int_ior / ext_ior``, ``sigma_a_per_m`` the absorption of the
            medium on the interior side (0 for glass), ``alpha`` the GGX roughness (0 = smooth).

    Returns:
        ``eta`` (N,) float32 (0 = not an interface: use the shape's BSDF; negative = a backdrop shape,
        where paths end after a non-specular bounce), ``sigma`` (3, N) float32 and ``alpha`` (N,) float32.
    """
    shapes = list(scene.shapes())
    ids = [shape_registry_id(s) for s in shapes]
    n = max(ids, default=0) + 1
    eta = np.zeros(n, dtype=np.float32)
    sigma = np.zeros((3, n), dtype=np.float32)
    alpha = np.zeros(n, dtype=np.float32)
    for shape, i in zip(shapes, ids):
        entry = interfaces.get(shape.id())
        if entry is not None:
            eta[i] = float(entry[0])
            sigma[:, i] = np.asarray(entry[1], dtype=np.float32)
            alpha[i] = float(entry[2])
    return eta, sigma, alpha


def _mis(pdf_a: Any, pdf_b: Any) -> Any:
    """Power-heuristic MIS weight of strategy a against b."""
    a2, b2 = dr.square(pdf_a), dr.square(pdf_b)
    w = a2 / (a2 + b2)
    return dr.select(dr.isfinite(w), w, 0.0)


#: Dielectric interfaces a shadow ray may pass on its way to an emitter (a vessel crossed straight: 2-4, a filled
#: one up to 6); one more interface than this counts as occluded.
SHADOW_HOPS = 6


@dr.syntax
def _shadow_transmittance(scene: Any, si: Any, ds: Any, eta_table: Any, sigma_table: Any, active: Any
                          ) -> tuple[Any, Any]:
    """Transmittance of the straight segment from ``si`` to the emitter sample ``ds`` through dielectric interfaces.

    Each interface passes ``1 - F`` (Fresnel at its incidence) and a segment leaving an absorbing liquid its
    Beer–Lambert factor; an opaque surface blocks. Returns ``(transmittance, crossed an interface)``. An
    any-hit test comes first; only the rays it stops walk the interfaces, in a loop of their own (so the
    clear majority pays one shadow test, as before).
    """
    T = mi.Spectrum(1.0)
    through = mi.Bool(False)
    ray = si.spawn_ray_to(ds.p)
    open_ = mi.Bool(active) & scene.ray_test(ray, active)
    T[open_] = 0.0
    prev_p = mi.Point3f(si.p)
    T_glass = mi.Spectrum(1.0)
    hops = mi.UInt32(0)
    while open_:
        s_si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.Minimal, coherent=False, active=open_)
        hit = s_si.is_valid()
        sid = dr.reinterpret_array(mi.UInt32, s_si.shape)
        s_eta = dr.gather(mi.Float, eta_table, sid, hit)
        glassy = hit & (s_eta > 0)
        sigma = dr.gather(mi.Color3f, sigma_table, sid, glassy)
        cos_i = -dr.dot(ray.d, s_si.n)  # geometric normal: the side the ray arrives from
        leaving = glassy & (cos_i < 0)
        T_glass[leaving] *= dr.exp(-sigma * dr.norm(s_si.p - prev_p))
        r_i = mi.fresnel(cos_i, dr.select(glassy, s_eta, 1.0))[0]
        T_glass[glassy] *= 1.0 - r_i
        through |= glassy
        T[~hit] = T_glass  # past the last interface the way is clear (the any-hit test saw only glass)
        prev_p[glassy] = s_si.p
        ray[glassy] = s_si.spawn_ray_to(ds.p)
        hops += 1
        open_ = glassy & (hops <= SHADOW_HOPS)  # an opaque hit, or too many interfaces: T stays 0
    return T, through


def _shadow_blocked(scene: Any, si: Any, ds: Any, eta_table: Any, sigma_table: Any, active: Any) -> tuple[Any, Any]:
    """Visibility of the emitter sample with every surface opaque (``caustics=True``): ``(0 or 1, False)``."""
    blocked = scene.ray_test(si.spawn_ray_to(ds.p), active)
    return dr.select(blocked, mi.Spectrum(0.0), mi.Spectrum(1.0)), mi.Bool(False)


@dr.syntax
def _radiance(scene: Any, sampler: Any, ray: Any, eta_table: Any, sigma_table: Any, alpha_table: Any,
              max_depth: int, rr_depth: int, caustics: bool = False) -> Any:
    """Radiance along camera rays (Spectrum per lane), traced into one symbolic loop.

    ``caustics``: trace light through glass physically (shadow rays stop at glass) instead of the
    transparent shadows described in the module notes.
    """
    shadow_fn = _shadow_blocked if caustics else _shadow_transmittance
    drop_caustic_paths = mi.Bool(not caustics)
    ctx = mi.BSDFContext()
    L = mi.Spectrum(0.0)
    beta = mi.Spectrum(1.0)
    eta = mi.Float(1.0)
    depth = mi.UInt32(0)
    active = mi.Bool(True)
    prev_si = dr.zeros(mi.SurfaceInteraction3f)
    prev_pdf = mi.Float(1.0)
    prev_delta = mi.Bool(True)
    from_diffuse = mi.Bool(False)  # the last vertex that was not a dielectric interface scattered non-specularly
    via_glass = mi.Bool(False)  # ... and the path has crossed an interface since then (a caustic path)
    while dr.hint(active, max_iterations=max_depth, label="transgrasp_glass_path"):
        si = scene.ray_intersect(ray, ray_flags=mi.RayFlags.All, coherent=(depth == 0))
        valid = si.is_valid()
        sid = dr.reinterpret_array(mi.UInt32, si.shape)
        iface_eta = dr.gather(mi.Float, eta_table, sid, valid)
        sigma = dr.gather(mi.Color3f, sigma_table, sid, valid)
        alpha = dr.gather(mi.Float, alpha_table, sid, valid)
        # Beer–Lambert over the segment just travelled if it ran inside an absorbing liquid; its length
        # from the previous surface point (the ray starts a self-intersection offset beyond it)
        leaving = valid & (dr.dot(si.n, ray.d) > 0)
        length = dr.select(depth > 0, dr.norm(si.p - prev_si.p), si.t)
        beta[leaving] *= dr.exp(-sigma * length)
        # emission reached by the previous BSDF sample (MIS against emitter sampling)
        ds = mi.DirectionSample3f(scene, si=si, ref=prev_si)
        em_pdf = scene.pdf_emitter_direction(prev_si, ds, ~prev_delta)
        L += dr.select(via_glass & drop_caustic_paths, 0.0, beta * _mis(prev_pdf, em_pdf) * ds.emitter.eval(si, active))
        # the room behind the bench (eta < 0) is seen directly and through glass, but a path that meets it after a
        # non-specular bounce ends there: its light on the bench is left out (the room would double the path lengths)
        active_next = active & valid & (depth + 1 < max_depth) & ~((iface_eta < 0) & from_diffuse)
        iface = iface_eta > 0
        # dielectric interface: reflect with the Fresnel reflectance about the (micro)normal m, else refract
        u_m = sampler.next_2d(active_next)
        tan_m = alpha * dr.sqrt(u_m.x / dr.maximum(1.0 - u_m.x, 1e-6))
        cos_m = dr.rsqrt(1.0 + dr.square(tan_m))
        sin_m = tan_m * cos_m
        sin_phi, cos_phi = dr.sincos(dr.two_pi * u_m.y)
        m = mi.Vector3f(sin_m * cos_phi, sin_m * sin_phi, cos_m)
        cos_i = dr.dot(si.wi, m)
        r_i, cos_t, eta_it, eta_ti = mi.fresnel(cos_i, iface_eta)
        reflect = sampler.next_1d(active_next) <= r_i
        wo_iface = dr.select(reflect, 2.0 * cos_i * m - si.wi, m * (cos_i * eta_ti + cos_t) - si.wi * eta_ti)
        w_iface = dr.select(reflect, 1.0, dr.square(eta_ti))
        # any other surface: emitter sampling, then BSDF sampling
        surf = active_next & ~iface
        bsdf = si.bsdf(ray)
        act_em = surf & mi.has_flag(bsdf.flags(), mi.BSDFFlags.Smooth)
        ds_em, em_weight = scene.sample_emitter_direction(si, sampler.next_2d(), False, act_em)
        act_em &= ds_em.pdf != 0
        shadow, through = shadow_fn(scene, si, ds_em, eta_table, sigma_table, act_em)
        b_val, b_pdf, bs, b_weight = bsdf.eval_pdf_sample(ctx, si, si.to_local(ds_em.d), sampler.next_1d(),
                                                          sampler.next_2d(), surf)
        # through glass, emitter sampling is the only strategy (BSDF paths through glass are not counted)
        mis_em = dr.select(ds_em.delta | through, 1.0, _mis(ds_em.pdf, b_pdf))
        L[act_em] += beta * shadow * em_weight * b_val * mis_em
        ray = si.spawn_ray(si.to_world(dr.select(iface, wo_iface, bs.wo)))
        beta *= dr.select(iface, mi.Spectrum(w_iface), b_weight)
        eta *= dr.select(iface, dr.select(reflect, 1.0, eta_it), bs.eta)
        via_glass = dr.select(iface, via_glass | from_diffuse, False)
        from_diffuse = dr.select(iface, from_diffuse, ~mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta))
        prev_si = si
        prev_pdf = dr.select(iface, 1.0, bs.pdf)
        prev_delta = iface | mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta)
        depth[valid] += 1
        beta_max = dr.max(beta)
        rr_prob = dr.minimum(beta_max * dr.square(eta), 0.95)
        rr_active = depth >= rr_depth
        beta[rr_active] *= dr.rcp(rr_prob)
        active = active_next & (~rr_active | (sampler.next_1d() < rr_prob)) & (beta_max != 0)
    return L


def render_radiance(scene: Any, sensor: Any, eta: np.ndarray, sigma: np.ndarray, *, width: int, height: int,
                    spp: int, seed: int, max_depth: int, rr_depth: int, alpha: np.ndarray | None = None,
                    caustics: bool = False) -> np.ndarray:
    """Mean radiance per pixel, (H, W, 3) float32; same seed, same bytes.

    Lane ``i`` of a pass traces sample ``i % spp_pass`` of pixel ``i // spp_pass`` (row-major),
    at a uniformly jittered position in the pixel; ``sensor`` maps film positions in
    ``[0, 1]^2`` to camera rays.
    """
    n_pix = width * height
    spp_pass = int(spp)
    while n_pix * spp_pass > MAX_LANES and spp_pass % 2 == 0:
        spp_pass //= 2
    passes = int(spp) // spp_pass
    eta_table = mi.Float(np.ascontiguousarray(eta, dtype=np.float32))
    # interleaved (r, g, b) per shape, read with a packed gather: a (3, N) table would put N in the kernel
    sigma_table = mi.Float(np.ascontiguousarray(np.asarray(sigma, dtype=np.float32).T).ravel())
    alpha_table = mi.Float(np.ascontiguousarray(np.zeros_like(eta) if alpha is None else alpha, dtype=np.float32))
    total = np.zeros((n_pix, 3), dtype=np.float64)
    for k in range(passes):
        lanes = n_pix * spp_pass
        sampler = mi.load_dict({"type": "independent", "sample_count": spp_pass})
        # an opaque seed: a literal one would be compiled into the kernel, a new kernel per sample
        sampler.seed(dr.opaque(mi.UInt32, (int(seed) * 1_000_003 + k) & 0x7FFFFFFF), lanes)
        pixel = dr.arange(mi.UInt32, lanes) // spp_pass
        pos = mi.Vector2f(mi.Float(pixel % width), mi.Float(pixel // width)) + sampler.next_2d()
        film_pos = pos * mi.ScalarVector2f(1.0 / width, 1.0 / height)
        ray, ray_weight = sensor.sample_ray(0.0, sampler.next_1d(), film_pos, mi.Point2f(0.5))
        L = _radiance(scene, sampler, mi.Ray3f(ray), eta_table, sigma_table, alpha_table, int(max_depth),
                      int(rr_depth), bool(caustics)) * ray_weight
        ok = dr.isfinite(L.x) & dr.isfinite(L.y) & dr.isfinite(L.z)  # a NaN sample would poison its pixel
        L = dr.select(ok, L, 0.0)
        dr.eval(L)  # one kernel for all three channels
        sums = [np.asarray(dr.block_sum(L[c], spp_pass), dtype=np.float64) for c in range(3)]
        total += np.stack(sums, axis=-1)
    return (total / float(spp)).reshape(height, width, 3).astype(np.float32)
