"""The ground of the MuJoCo model: the floor, the obstacle boxes, and who touches whom.

Contacts: only sole-floor and sole/toes/shank-obstacle pairs exist (contype/conaffinity);
obstacles do not touch the floor and the legs never touch each other. Friction 1.0 (condim
3), MuJoCo's default soft-contact parameters (the standing feet sink ~0.5 mm).
"""

from __future__ import annotations

import mujoco

# Collision bit masks: a pair collides if contype of one & conaffinity of the other is nonzero.
FLOOR_BIT = 1
OBSTACLE_BIT = 2
OBSTACLE_PARK_X = -100.0  # m, far behind the start: where unused obstacles wait
_OBSTACLE_RGBA = [0.8, 0.4, 0.1, 1.0]


def geom_friction(sliding: float) -> list[float]:
    """Geom friction: the sliding coefficient, MuJoCo's default torsional and rolling ones."""
    return [sliding, 0.005, 0.0001]


def add_floor(spec: mujoco.MjSpec, friction: float) -> None:
    """The floor plane "floor" (checkered), touched by the soles only."""
    grid = spec.add_texture(
        name="grid",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.35, 0.4, 0.45],
        rgb2=[0.25, 0.3, 0.35],
        width=300,
        height=300,
    )
    floor_material = spec.add_material(name="floor", texrepeat=[4.0, 4.0], texuniform=True)
    floor_material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = grid.name
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[0.0, 0.0, 0.05],
        contype=FLOOR_BIT,
        conaffinity=0,
        condim=3,
        friction=geom_friction(friction),
        material="floor",
    )


def add_obstacles(
    spec: mujoco.MjSpec, n: int, max_height: float, depth: float, width: float, friction: float
) -> None:
    """``n`` mocap boxes "obstacle_<i>" (m: ``max_height`` tall, ``depth`` along x, ``width``
    along y), parked far behind the start; the task moves them onto the path."""
    for i in range(n):
        obstacle = spec.worldbody.add_body(
            name=f"obstacle_{i}", mocap=True, pos=[OBSTACLE_PARK_X, 0.0, -max_height]
        )
        obstacle.add_geom(
            name=f"obstacle_{i}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[0.5 * depth, 0.5 * width, 0.5 * max_height],
            contype=OBSTACLE_BIT,
            conaffinity=0,
            condim=3,
            friction=geom_friction(friction),
            rgba=_OBSTACLE_RGBA,
        )
