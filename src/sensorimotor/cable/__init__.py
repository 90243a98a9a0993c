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

from sensorimotor._lazy import lazy_exports

# Public names and the submodule defining each: imported on first use, so that
# `import sensorimotor.cable` (and the command line's start-up) stays light.
_EXPORTS = {
    "CableEnd": "pipeline",
    "CableGrasps": "pipeline",
    "CableOptions": "pipeline",
    "CONFIDENCE_WEIGHTS": "pipeline",
    "ConnectorEstimate": "grasp",
    "ELLIPSE_METHODS": "ellipse",
    "Ellipse": "ellipse",
    "EndCues": "pipeline",
    "GraspOptions": "grasp",
    "GraspPose": "grasp",
    "NoCable": "segment",
    "SegmentOptions": "segment",
    "Segmentation": "segment",
    "Tangent": "ellipse",
    "TangentOptions": "ellipse",
    "Trace": "trace",
    "TraceOptions": "trace",
    "angle_difference_deg": "grasp",
    "arc_length": "trace",
    "as_bgr_uint8": "segment",
    "background_score": "segment",
    "binarize": "segment",
    "blob_contrast": "segment",
    "closest_point_on_ellipse": "ellipse",
    "colour_score": "segment",
    "edge_sharpness": "segment",
    "confidence_inputs": "pipeline",
    "cross_sections": "trace",
    "end_confidence": "pipeline",
    "estimate_grasps": "pipeline",
    "find_connector": "grasp",
    "find_start": "trace",
    "fit_ellipse": "ellipse",
    "fit_ellipse_direct": "ellipse",
    "fit_line": "ellipse",
    "grasp_tangent": "grasp",
    "otsu_bimodality": "segment",
    "point_at_arc_length": "trace",
    "project_to_polyline": "trace",
    "recentre_near_end": "grasp",
    "resample_polyline": "trace",
    "score_image": "segment",
    "segment_cable": "segment",
    "select_cable": "segment",
    "spline_tangent": "ellipse",
    "tangent_at": "ellipse",
    "trace_cable": "trace",
    "undirected_angle_deg": "grasp",
    "world_pose": "grasp",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
