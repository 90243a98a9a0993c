"""Stereo dart tracking: segmentation, Kalman filtering, trajectories, impact prediction.

After Linderoth, Robertsson, Åström and Johansson, "Vision Based Tracker for Dart-Catching
Robot" (IFAC 2009): colour segmentation with integral images, a ballistic Kalman filter
with gravity as input, several trajectories at once, and the hit point predicted on the
board plane with its covariance. Extended with several darts per frame, an ROI mode, a
pinhole-model update, drag, RTS smoothing and the dart's orientation.
"""

from sensorimotor.tracking.impact import Board, Impact, NoImpact, predict_impact
from sensorimotor.tracking.io import FolderSource, load_board, load_timestamps
from sensorimotor.tracking.kalman import FilterOptions, Update, predict, update
from sensorimotor.tracking.manager import (
    CameraObservation,
    ManagerOptions,
    StepResult,
    TrackReport,
    TrajectoryManager,
)
from sensorimotor.tracking.pipeline import (
    FramePrediction,
    FrameSet,
    Tracker,
    TrackerOptions,
    track_sequence,
)
from sensorimotor.tracking.segment import Detections, SegmentOptions, detect_darts
from sensorimotor.tracking.smoother import rts_smooth, smooth_history

__all__ = [
    "Board",
    "CameraObservation",
    "Detections",
    "FilterOptions",
    "FolderSource",
    "FramePrediction",
    "FrameSet",
    "Impact",
    "ManagerOptions",
    "NoImpact",
    "SegmentOptions",
    "StepResult",
    "TrackReport",
    "Tracker",
    "TrackerOptions",
    "TrajectoryManager",
    "Update",
    "detect_darts",
    "load_board",
    "load_timestamps",
    "predict",
    "predict_impact",
    "rts_smooth",
    "smooth_history",
    "track_sequence",
    "update",
]
