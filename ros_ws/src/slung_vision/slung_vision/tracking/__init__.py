"""Frame analysis: find the load in each video frame and measure its swing angle.

Pure numpy/OpenCV; no rclpy. The package is split by job:

- :mod:`.config`: the detection specs, :class:`TrackerConfig` and :class:`FrameMeasurement`;
- :mod:`.detectors`: the typed detectors (:class:`~.detectors.BlobDetector` states the
  contract of a blob detector);
- :mod:`.tracker`: :class:`FrameTracker`, the gates, the sub-pixel centroid, the confidence;
- :mod:`.occlusion`: the pendulum-aware prediction between sightings and its gate;
- :mod:`.annotate`: drawing a measurement on a frame;
- :mod:`.imaging`: the small image computations they share.

The method is described in docs/vision.md. The names below are the public ones.
"""
from slung_vision.tracking.annotate import annotate
from slung_vision.tracking.config import (
                                          CAMERA_VIEWS,
                                          MEASUREMENT_COLUMNS,
                                          REQUIRED_MEASUREMENT_COLUMNS,
                                          BackgroundDetection,
                                          Detection,
                                          FrameMeasurement,
                                          HsvDetection,
                                          TemplateDetection,
                                          ThresholdDetection,
                                          TrackerConfig,
)
from slung_vision.tracking.tracker import FrameTracker

__all__ = ['CAMERA_VIEWS', 'MEASUREMENT_COLUMNS', 'REQUIRED_MEASUREMENT_COLUMNS',
           'BackgroundDetection', 'Detection', 'FrameMeasurement', 'FrameTracker',
           'HsvDetection', 'TemplateDetection', 'ThresholdDetection', 'TrackerConfig',
           'annotate']
