"""Materials of the bench scenes: indices of refraction and the coated BSDF every opaque surface uses.

Mitsuba BSDF dicts (:class:`~transgrasp.synth.render.RenderPiece` ``bsdf``); glass and liquid interfaces are
built in :mod:`transgrasp.synth.vessels`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = [
    "AIR_IOR",
    "NOMINAL_GLASS_IOR",
    "WATER_IOR",
    "coated",
]

AIR_IOR = 1.000277
WATER_IOR = 1.33
#: Glass IOR on the far side of an opaque liquid's coating. Mitsuba's ``plastic`` compiles its IOR
#: into the kernel, so a per-vessel value would cost a kernel per scene; the highlight barely changes.
NOMINAL_GLASS_IOR = 1.5


def coated(base: Any, alpha: float, metallic: float = 0.0) -> dict[str, Any]:
    """Disney ``principled`` BSDF: rough dielectric coat over a diffuse base (metallic 0) or a rough metal.

    ``alpha`` is the GGX roughness (principled ``roughness = sqrt(alpha)``). Used instead of
    ``roughplastic``, whose constructor integrates its coating tables (~70 ms a surface) and
    whose IOR is compiled into the kernel; ``specular`` 0.5 is an IOR of 1.5.
    """
    return {"type": "principled", "base_color": base, "roughness": float(np.sqrt(alpha)), "metallic": float(metallic)}
