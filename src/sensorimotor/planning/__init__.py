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

from sensorimotor._lazy import lazy_exports

# Public names and the submodule defining each: imported on first use, so that
# `import sensorimotor.planning` (and the command line's start-up) stays light.
_EXPORTS = {
    "Arm": "arm",
    "Bug2Planner": "planner",
    "CSpaceGrid": "oracle",
    "Event": "planner",
    "FollowChoice": "contacts",
    "Obstacle": "world",
    "OracleVerdict": "oracle",
    "PathCheck": "oracle",
    "PlanResult": "planner",
    "PlannerOptions": "planner",
    "ProximitySkin": "skin",
    "SimulatedRun": "simulate",
    "SimulatedSkin": "skin",
    "SkinOptions": "skin",
    "SkinReading": "skin",
    "World": "world",
    "adjugate": "tangent",
    "arm_clearance": "world",
    "body_jacobians": "arm",
    "body_points": "arm",
    "bug2_bound": "oracle",
    "check_path": "oracle",
    "clearance_grid": "oracle",
    "contact_types": "tangent",
    "cspace_normals": "tangent",
    "follow_direction": "contacts",
    "fuse_readings": "planner",
    "mline_targets": "planner",
    "motion_bound": "arm",
    "oracle_verdict": "oracle",
    "parse_angles": "simulate",
    "parse_limits": "simulate",
    "plan": "planner",
    "sensor_layout": "skin",
    "shortest_path": "oracle",
    "simulate": "simulate",
    "tangent_type1": "tangent",
    "tangent_type2": "tangent",
    "tangent_type3": "tangent",
    "tangents": "tangent",
    "validate_polygon": "world",
    "wrap_angle": "arm",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
