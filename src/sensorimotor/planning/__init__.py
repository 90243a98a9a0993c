"""Sensor-based motion planning for a planar two-link arm with a proximity-sensing skin.

Cheung and Lumelsky, "Local path planning with proximity sensing for robot arm
manipulators" (1988): a skin of infrared sensor pairs, local tangents to obstacle images
in configuration space, and Lumelsky's Bug2-type global planner on the torus.

>>> import numpy as np
>>> from sensorimotor.planning import Arm, Obstacle, World, SimulatedSkin, plan
>>> arm = Arm((0.432, 0.432))
>>> world = World((Obstacle(np.array([[0.5, 0.1], [0.7, 0.1], [0.7, 0.3], [0.5, 0.3]])),))
>>> result = plan(arm, SimulatedSkin(arm, world), start=[-0.5, 0.3], goal=[1.2, 0.3])
>>> result.status
'reached'
"""

from sensorimotor.planning.arm import Arm, body_jacobians, body_points, motion_bound, wrap_angle
from sensorimotor.planning.contacts import FollowChoice, follow_direction
from sensorimotor.planning.oracle import (
    CSpaceGrid,
    OracleVerdict,
    PathCheck,
    bug2_bound,
    check_path,
    clearance_grid,
    oracle_verdict,
    shortest_path,
)
from sensorimotor.planning.planner import (
    Bug2Planner,
    Event,
    PlannerOptions,
    PlanResult,
    fuse_readings,
    mline_targets,
    plan,
)
from sensorimotor.planning.simulate import SimulatedRun, parse_angles, parse_limits, simulate
from sensorimotor.planning.skin import (
    ProximitySkin,
    SimulatedSkin,
    SkinOptions,
    SkinReading,
    sensor_layout,
)
from sensorimotor.planning.tangent import (
    adjugate,
    contact_types,
    cspace_normals,
    tangent_type1,
    tangent_type2,
    tangent_type3,
    tangents,
)
from sensorimotor.planning.world import Obstacle, World, arm_clearance, validate_polygon

__all__ = [
    "Arm",
    "Bug2Planner",
    "CSpaceGrid",
    "Event",
    "FollowChoice",
    "Obstacle",
    "OracleVerdict",
    "PathCheck",
    "PlanResult",
    "PlannerOptions",
    "ProximitySkin",
    "SimulatedRun",
    "SimulatedSkin",
    "SkinOptions",
    "SkinReading",
    "World",
    "adjugate",
    "arm_clearance",
    "body_jacobians",
    "body_points",
    "bug2_bound",
    "check_path",
    "clearance_grid",
    "contact_types",
    "cspace_normals",
    "follow_direction",
    "fuse_readings",
    "mline_targets",
    "motion_bound",
    "oracle_verdict",
    "parse_angles",
    "parse_limits",
    "plan",
    "sensor_layout",
    "shortest_path",
    "simulate",
    "tangent_type1",
    "tangent_type2",
    "tangent_type3",
    "tangents",
    "validate_polygon",
    "wrap_angle",
]
