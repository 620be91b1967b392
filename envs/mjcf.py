"""MJCF models of the MuJoCo tasks, generated from data: one body (ant or point) in one arena.

The generated files ship in ``envs/assets/`` and are what the environments load; regenerate them
after changing anything here with::

    python -m sb3_hrlmg.envs.mjcf

(a test checks that the shipped files equal this module's output).

Collision filtering, one bit per role: the floor and the walls collide with the ant (bit 1), the
walls also with the point (bit 2), and no body geom collides with another body geom
(``conaffinity=0``), so the ant does not collide with itself and the point does not touch the floor.

Point-mass dynamics: a sphere of radius 0.25 and mass 0.25 on two damped slide joints (damping 1),
force ``gear * action`` with gear 2, Euler integration (implicit in the damping) with timestep 0.05
and 2 substeps per action (0.1 s). The terminal speed is gear / damping = 2 units/s (0.2 per
action) with a time constant of mass / damping = 0.25 s (2.5 actions). Measured
(:func:`point_crossing_steps`): from rest, a constant full action along x covers the 20 units from
x = -10 to x = 10 in 103 primitive actions. Two long substeps rather than five short ones keep the
step cheap (about 5 us of physics); the cost is a soft impact, up to 0.1 into a wall at full speed,
never through one (walls are at least 0.5 thick and the point moves at most 0.1 per substep).
"""

from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

from sb3_hrlmg.envs.arenas import Arena, FourRoomsArena, ReacherArena

#: Folder of the shipped model files.
ASSET_DIR = Path(__file__).resolve().parent / "assets"

#: Collision bits (see the module docstring).
_ANT_BIT, _POINT_BIT = 1, 2
_FLOOR_RGBA = (0.55, 0.6, 0.65, 1.0)
_WALL_RGBA = (0.35, 0.25, 0.2, 1.0)


def _fmt(*values: float) -> str:
    return " ".join(format(float(v), ".6g") for v in values)


@dataclass(frozen=True)
class AntBody:
    """The HAC ant with the Gymnasium ant geometry.

    :param gear: motor gear (16 in the reacher arena, 15 in four rooms).
    """

    gear: float
    timestep: float = 0.02
    frame_skip: int = 15
    torso_radius: float = 0.25
    torso_height: float = 0.75
    hip_offset: float = 0.2
    upper_leg: float = 0.2
    lower_leg: float = 0.4
    leg_radius: float = 0.08
    density: float = 5.0
    armature: float = 1.0
    damping: float = 1.0
    hip_range: tuple[float, float] = (-30.0, 30.0)
    ankle_range: tuple[float, float] = (30.0, 70.0)

    #: Radius of the ant's footprint in x, y at the initial pose (legs included), with a small
    #: allowance; used as the margin to walls of a pinned start.
    footprint_radius: float = 0.9


@dataclass(frozen=True)
class PointBody:
    """A point mass (sphere) on two slide joints, x and y. Numbers in the module docstring."""

    radius: float = 0.25
    mass: float = 0.25
    damping: float = 1.0
    gear: float = 2.0
    timestep: float = 0.05
    frame_skip: int = 2

    @property
    def footprint_radius(self) -> float:
        return self.radius


#: Legs of the ant, in qpos and actuator order: (name suffix, x sign, y sign, ankle sign).
#: The ankle hinge axis is perpendicular to the leg in the horizontal plane; legs 2 and 3 bend with
#: negative angles.
_ANT_LEGS = ((1, 1.0, 1.0, 1.0), (2, -1.0, 1.0, -1.0), (3, -1.0, -1.0, -1.0), (4, 1.0, -1.0, 1.0))


def _add_world(root: ET.Element, arena: Arena, name: str) -> ET.Element:
    worldbody = ET.SubElement(root, "worldbody")
    extent = arena.half_extent
    ET.SubElement(worldbody, "light", name="sun", directional="true", pos=_fmt(0, 0, 4 * extent), dir=_fmt(0, 0, -1))
    ET.SubElement(
        worldbody,
        "geom",
        name="floor",
        type="plane",
        size=_fmt(extent + 1.0, extent + 1.0, 0.1),
        rgba=_fmt(*_FLOOR_RGBA),
        contype=str(_ANT_BIT),
        conaffinity=str(_ANT_BIT),
    )
    for i, wall in enumerate(arena.walls):
        half_h = wall.height / 2.0
        ET.SubElement(
            worldbody,
            "geom",
            name=f"wall_{i}",
            type="box",
            pos=_fmt(wall.center[0], wall.center[1], half_h),
            size=_fmt(wall.half_size[0], wall.half_size[1], half_h),
            rgba=_fmt(*_WALL_RGBA),
            contype=str(_ANT_BIT),
            conaffinity=str(_ANT_BIT | _POINT_BIT),
        )
    # Looking straight down (a camera looks along its -z axis), x to the right and y up in the
    # image; high enough that the vertical 45 degree field of view covers the walls with a margin.
    ET.SubElement(worldbody, "camera", name="top", pos=_fmt(0, 0, 1.1 * extent / 0.41421356), fovy="45")
    return worldbody


def _ant_xml(body: AntBody, arena: Arena, name: str) -> ET.Element:
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="degree", autolimits="true")
    ET.SubElement(root, "option", timestep=_fmt(body.timestep), integrator="RK4")
    default = ET.SubElement(root, "default")
    ET.SubElement(default, "joint", armature=_fmt(body.armature), damping=_fmt(body.damping))
    ET.SubElement(
        default,
        "geom",
        density=_fmt(body.density),
        friction=_fmt(1.0, 0.5, 0.5),
        condim="3",
        contype=str(_ANT_BIT),
        conaffinity="0",
        rgba=_fmt(0.8, 0.6, 0.4, 1.0),
    )
    ET.SubElement(default, "motor", ctrlrange=_fmt(-1, 1), gear=_fmt(body.gear))
    worldbody = _add_world(root, arena, name)
    torso = ET.SubElement(worldbody, "body", name="torso", pos=_fmt(0, 0, body.torso_height))
    # The free joint carries no armature or damping (as in the Gymnasium ant): only the leg
    # hinges get the defaults above.
    ET.SubElement(torso, "joint", name="root", type="free", armature="0", damping="0")
    ET.SubElement(torso, "geom", name="torso_geom", type="sphere", size=_fmt(body.torso_radius))
    actuator = ET.SubElement(root, "actuator")
    for idx, sx, sy, ankle_sign in _ANT_LEGS:
        hip = (sx * body.hip_offset, sy * body.hip_offset)
        upper = (sx * body.upper_leg, sy * body.upper_leg)
        lower = (sx * body.lower_leg, sy * body.lower_leg)
        leg = ET.SubElement(torso, "body", name=f"leg_{idx}", pos=_fmt(0, 0, 0))
        ET.SubElement(
            leg, "geom", name=f"aux_{idx}_geom", type="capsule", size=_fmt(body.leg_radius),
            fromto=_fmt(0, 0, 0, *hip, 0),
        )  # fmt: skip
        thigh = ET.SubElement(leg, "body", name=f"aux_{idx}", pos=_fmt(*hip, 0))
        ET.SubElement(thigh, "joint", name=f"hip_{idx}", type="hinge", axis=_fmt(0, 0, 1),
                      range=_fmt(*body.hip_range))  # fmt: skip
        ET.SubElement(
            thigh, "geom", name=f"leg_{idx}_geom", type="capsule", size=_fmt(body.leg_radius),
            fromto=_fmt(0, 0, 0, *upper, 0),
        )  # fmt: skip
        shin = ET.SubElement(thigh, "body", name=f"foot_{idx}", pos=_fmt(*upper, 0))
        lo, hi = body.ankle_range
        ankle_range = (lo, hi) if ankle_sign > 0 else (-hi, -lo)
        # The ankle hinge lies in the horizontal plane, perpendicular to the leg: (-1, 1, 0) for
        # the legs along (1, 1) and (-1, -1), (1, 1, 0) for the legs along (-1, 1) and (1, -1).
        axis = (-1.0, 1.0, 0.0) if idx in (1, 3) else (1.0, 1.0, 0.0)
        ET.SubElement(shin, "joint", name=f"ankle_{idx}", type="hinge", axis=_fmt(*axis),
                      range=_fmt(*ankle_range))  # fmt: skip
        ET.SubElement(
            shin, "geom", name=f"ankle_{idx}_geom", type="capsule", size=_fmt(body.leg_radius),
            fromto=_fmt(0, 0, 0, *lower, 0),
        )  # fmt: skip
    for idx, *_ in _ANT_LEGS:
        ET.SubElement(actuator, "motor", name=f"hip_{idx}", joint=f"hip_{idx}")
        ET.SubElement(actuator, "motor", name=f"ankle_{idx}", joint=f"ankle_{idx}")
    return root


def _point_xml(body: PointBody, arena: Arena, name: str) -> ET.Element:
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="degree", autolimits="true")
    ET.SubElement(root, "option", timestep=_fmt(body.timestep), integrator="Euler")
    worldbody = _add_world(root, arena, name)
    point = ET.SubElement(worldbody, "body", name="point", pos=_fmt(0, 0, body.radius))
    for axis_name, axis in (("x", (1, 0, 0)), ("y", (0, 1, 0))):
        ET.SubElement(point, "joint", name=f"slide_{axis_name}", type="slide", axis=_fmt(*axis),
                      damping=_fmt(body.damping))  # fmt: skip
    ET.SubElement(
        point, "geom", name="point_geom", type="sphere", size=_fmt(body.radius), mass=_fmt(body.mass),
        rgba=_fmt(0.85, 0.3, 0.2, 1.0), contype=str(_POINT_BIT), conaffinity="0", condim="3",
    )  # fmt: skip
    actuator = ET.SubElement(root, "actuator")
    for axis_name in ("x", "y"):
        ET.SubElement(actuator, "motor", name=f"force_{axis_name}", joint=f"slide_{axis_name}",
                      ctrlrange=_fmt(-1, 1), gear=_fmt(body.gear))  # fmt: skip
    return root


#: The shipped models: file name -> (body, arena).
MODELS: dict[str, tuple[AntBody | PointBody, Arena]] = {
    "ant_reacher.xml": (AntBody(gear=16.0), ReacherArena()),
    "ant_four_rooms.xml": (AntBody(gear=15.0), FourRoomsArena()),
    "point_reacher.xml": (PointBody(), ReacherArena()),
    "point_four_rooms.xml": (PointBody(), FourRoomsArena()),
}


def build_xml(body: AntBody | PointBody, arena: Arena, name: str) -> str:
    """The MJCF text of ``body`` in ``arena``."""
    root = _ant_xml(body, arena, name) if isinstance(body, AntBody) else _point_xml(body, arena, name)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def model_xml(filename: str) -> str:
    """The generator's text for one of the shipped files (a key of :data:`MODELS`)."""
    body, arena = MODELS[filename]
    return build_xml(body, arena, filename.removesuffix(".xml"))


def asset_path(filename: str) -> Path:
    """Path of a shipped model file."""
    return ASSET_DIR / filename


def write_assets(directory: Path = ASSET_DIR) -> list[Path]:
    """(Re)write every shipped model file into ``directory``."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for filename in MODELS:
        path = directory / filename
        path.write_text(model_xml(filename), encoding="utf-8")
        written.append(path)
    return written


def point_crossing_steps(distance: float = 20.0, max_steps: int = 1000) -> int:
    """Primitive actions the point needs, from rest and at full force along x, to travel ``distance``.

    Measured in a wall-free copy of the point model (the number quoted in the module docstring).
    """
    import mujoco

    body = PointBody()
    root = _point_xml(body, Arena("free", (), (-1e3, -1e3), (1e3, 1e3)), "point_free")
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    data = mujoco.MjData(model)
    data.ctrl[:] = (1.0, 0.0)
    for step in range(1, max_steps + 1):
        mujoco.mj_step(model, data, nstep=body.frame_skip)
        if data.qpos[0] >= distance:
            return step
    return -1


def main() -> None:
    for path in write_assets():
        print(f"wrote {path}")
    print(f"point crossing of 20 units: {point_crossing_steps()} primitive actions", file=sys.stderr)


if __name__ == "__main__":
    main()
