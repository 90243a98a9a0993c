"""Scene and sensor simulators: each emits what a real sensor would, plus ground truth.

- :mod:`~sensorimotor.sim.chessboard` -- ray-traced chessboard views for calibration;
- :mod:`~sensorimotor.sim.cables` -- cable photos with connectors, lighting and clutter;
- :mod:`~sensorimotor.sim.grasp_scenes` -- top-down RGB-D scenes with antipodal grasps;
- :mod:`~sensorimotor.sim.darts` -- dart throws seen by cameras through a Bayer mosaic;
- :mod:`~sensorimotor.sim.worlds` -- random polygon worlds for the arm planner.

Names are re-exported lazily: ``import sensorimotor.sim`` imports no simulator.
"""

from sensorimotor._lazy import lazy_exports

# Public names and the module defining each, imported on first use.
_EXPORTS = {
    # chessboard
    "ChessboardRenderOptions": "chessboard",
    "ChessboardView": "chessboard",
    "PixelRays": "chessboard",
    "StereoChessboardViews": "chessboard",
    "board_outline": "chessboard",
    "default_stereo_rig": "chessboard",
    "pixel_rays": "chessboard",
    "random_board_poses": "chessboard",
    "render_chessboard": "chessboard",
    "render_stereo_views": "chessboard",
    "write_stereo_views": "chessboard",
    # cables
    "LIGHTING": "cables",
    "CableScene": "cables",
    "CableSceneOptions": "cables",
    "TrueGrasps": "cables",
    "render_cable": "cables",
    "simulate_cable_scene": "cables",
    "simulate_table_scene": "cables",
    "true_grasps": "cables",
    "write_cable_scenes": "cables",
    # darts
    "dart_rig": "darts",
    "dart_board": "darts",
    "make_scene": "darts",
    "sample_throw": "darts",
    "simulate_sequence": "darts",
    "simulate_throws": "darts",
    "analytic_observations": "darts",
    "render_frame": "darts",
    "flight": "darts",
    "impact_truth": "darts",
    "ThrowOptions": "darts",
    "RenderOptions": "darts",
    "DartSequence": "darts",
    "DartTruth": "darts",
    "GRAVITY": "darts",
    # grasp_scenes
    "GraspScene": "grasp_scenes",
    "GraspSceneOptions": "grasp_scenes",
    "render_grasp_scene": "grasp_scenes",
    "scene_grasps": "grasp_scenes",
    # worlds
    "STRATA": "worlds",
    "GeneratedWorld": "worlds",
    "WorldOptions": "worlds",
    "random_world": "worlds",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
