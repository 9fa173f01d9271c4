"""Labware collision pieces and mass properties in MuJoCo: the vessel compiles and rests on its base."""

from __future__ import annotations

import mujoco
import pytest

from transgrasp.labware import make_vessel


def _mjcf(name: str, fill: float) -> str:
    v = make_vessel(name)
    mp = v.mass_properties(fill)
    assets, geoms = [], []
    for p in v.collision_pieces(sectors=12):
        if p.kind == "box":
            pos = " ".join(f"{x:.9g}" for x in p.T_obj_piece.translation)
            quat = " ".join(f"{x:.9g}" for x in p.T_obj_piece.quaternion)
            size = " ".join(f"{x:.9g}" for x in p.half_sizes_m)
            geoms.append(f'<geom name="{p.name}" type="box" size="{size}" pos="{pos}" quat="{quat}"/>')
        else:
            verts = " ".join(f"{x:.9g}" for x in p.vertices_m.reshape(-1))
            assets.append(f'<mesh name="m_{p.name}" vertex="{verts}"/>')
            geoms.append(f'<geom name="{p.name}" type="mesh" mesh="m_{p.name}"/>')
    I = mp.inertia_kg_m2
    full = " ".join(f"{x:.9g}" for x in (I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]))
    com = " ".join(f"{x:.9g}" for x in mp.com_m)
    return f"""<mujoco model="labware_{name}">
  <option timestep="0.002" cone="elliptic" impratio="10"/>
  <asset>{"".join(assets)}</asset>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="vessel" pos="0 0 0.01">
      <freejoint name="vessel_free"/>
      <inertial pos="{com}" mass="{mp.mass_kg:.9g}" fullinertia="{full}"/>
      {"".join(geoms)}
    </body>
  </worldbody>
</mujoco>"""


@pytest.mark.parametrize("name", ["beaker_100ml", "erlenmeyer_50ml"])
def test_vessel_settles_upright_on_its_base(name: str) -> None:
    model = mujoco.MjModel.from_xml_string(_mjcf(name, 0.5))
    data = mujoco.MjData(model)
    for _ in range(400):  # 0.8 s: drop 1 cm and settle
        mujoco.mj_step(model, data)
    assert all(w.number == 0 for w in data.warning)  # no MuJoCo warnings
    z = data.qpos[2]
    quat = data.qpos[3:7]
    assert abs(z) < 1e-3  # the outer bottom (obj origin) rests on the floor
    assert abs(abs(quat[0]) - 1.0) < 1e-4  # still upright
    assert model.body_mass[1] == pytest.approx(make_vessel(name).mass_properties(0.5).mass_kg)
