"""Cable grasping from one RGB image: segmentation, a bidirectional sliding-window trace,
ellipse fitting and a grasp pose at each end (after "Estimation of Grasping Position and
Orientation Based on Sliding Window and Ellipse Fitting").

Every stage is a function of its own; :func:`estimate_grasps` chains them::

    from sensorimotor.cable import estimate_grasps
    result = estimate_grasps(image_bgr)          # CableGrasps, or a falsy NoCable
    if result:
        for end in result.ends:
            print(end.grasp_uv, end.cable_angle_deg, end.tangent_method)
    else:
        print(result)                            # "no cable found: <reason>"
"""

from sensorimotor.cable.ellipse import (
    ELLIPSE_METHODS,
    Ellipse,
    Tangent,
    TangentOptions,
    closest_point_on_ellipse,
    fit_ellipse,
    fit_ellipse_direct,
    fit_line,
    spline_tangent,
    tangent_at,
)
from sensorimotor.cable.grasp import (
    ConnectorEstimate,
    GraspOptions,
    GraspPose,
    angle_difference_deg,
    find_connector,
    grasp_tangent,
    undirected_angle_deg,
    world_pose,
)
from sensorimotor.cable.pipeline import CableEnd, CableGrasps, CableOptions, estimate_grasps
from sensorimotor.cable.segment import (
    NoCable,
    Segmentation,
    SegmentOptions,
    as_bgr_uint8,
    background_score,
    binarize,
    colour_score,
    otsu_bimodality,
    score_image,
    segment_cable,
    select_cable,
)
from sensorimotor.cable.trace import (
    Trace,
    TraceOptions,
    arc_length,
    cross_sections,
    find_start,
    point_at_arc_length,
    project_to_polyline,
    resample_polyline,
    trace_cable,
)

__all__ = [
    "ELLIPSE_METHODS",
    "CableEnd",
    "CableGrasps",
    "CableOptions",
    "ConnectorEstimate",
    "Ellipse",
    "GraspOptions",
    "GraspPose",
    "NoCable",
    "SegmentOptions",
    "Segmentation",
    "Tangent",
    "TangentOptions",
    "Trace",
    "TraceOptions",
    "angle_difference_deg",
    "arc_length",
    "as_bgr_uint8",
    "background_score",
    "binarize",
    "closest_point_on_ellipse",
    "colour_score",
    "cross_sections",
    "estimate_grasps",
    "find_connector",
    "find_start",
    "fit_ellipse",
    "fit_ellipse_direct",
    "fit_line",
    "grasp_tangent",
    "otsu_bimodality",
    "point_at_arc_length",
    "project_to_polyline",
    "resample_polyline",
    "score_image",
    "segment_cable",
    "select_cable",
    "spline_tangent",
    "tangent_at",
    "trace_cable",
    "undirected_angle_deg",
    "world_pose",
]
