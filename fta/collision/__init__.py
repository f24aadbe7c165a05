"""Self-collision of an arm: its collision geometry, the link pairs checked (an SRDF's disabled
pairs removed, or an automatic list) and a batched check (docs/collisions.md)."""

from fta.collision.geometry import (
    HULL_MODEL,
    URDF_MODEL,
    collision_geometry,
    collision_models,
    model_file,
    own_collision_elements,
)
from fta.collision.self_collision import (
    COLLISIONS,
    Collisions,
    DisabledPair,
    SelfCollision,
    check_collisions,
    check_options,
    resolve,
    self_collision,
)
from fta.collision.srdf import disabled_pairs, read_srdf, shipped_srdf

__all__ = [
    "COLLISIONS",
    "HULL_MODEL",
    "URDF_MODEL",
    "Collisions",
    "DisabledPair",
    "SelfCollision",
    "check_collisions",
    "check_options",
    "collision_geometry",
    "collision_models",
    "disabled_pairs",
    "model_file",
    "own_collision_elements",
    "read_srdf",
    "resolve",
    "self_collision",
    "shipped_srdf",
]
