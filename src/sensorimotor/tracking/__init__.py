"""Stereo dart tracking: segmentation, Kalman filtering, trajectories, impact prediction.

After Linderoth, Robertsson, Åström and Johansson, "Vision Based Tracker for Dart-Catching
Robot" (IFAC 2009): colour segmentation with integral images, a ballistic Kalman filter
with gravity as input, several trajectories at once, and the hit point predicted on the
board plane with its covariance. Extended with several darts per frame, an ROI mode, a
pinhole-model update, drag, RTS smoothing and the dart's orientation.
"""

from sensorimotor._lazy import lazy_exports

# Public names and the submodule defining each: imported on first use, so that
# `import sensorimotor.tracking` (and the command line's start-up) stays light.
_EXPORTS = {
    "Board": "impact",
    "CameraObservation": "manager",
    "Detections": "segment",
    "FilterOptions": "kalman",
    "FolderSource": "io",
    "FramePrediction": "pipeline",
    "FrameSet": "pipeline",
    "Impact": "impact",
    "ManagerOptions": "manager",
    "NoImpact": "impact",
    "SegmentOptions": "segment",
    "StepResult": "manager",
    "TrackReport": "manager",
    "StepTiming": "pipeline",
    "Tracker": "pipeline",
    "TrackerOptions": "pipeline",
    "TrajectoryManager": "manager",
    "Update": "kalman",
    "detect_darts": "segment",
    "load_board": "io",
    "load_timestamps": "io",
    "predict": "kalman",
    "predict_impact": "impact",
    "rts_smooth": "smoother",
    "smooth_history": "smoother",
    "track_sequence": "pipeline",
    "update": "kalman",
}

__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
