"""The tracker: finds the load in each frame of one video and measures its swing angle.

Pure numpy/OpenCV; no rclpy. The node and ``slung-track`` call :class:`FrameTracker`
frame by frame (through :class:`~slung_vision.session.TrackingSession`), so both give
the same numbers. The method (detection on a coarse grid, opening, gates, the
edge-aware sub-pixel centroid, the confidence) is in docs/vision.md.
"""
from __future__ import annotations

import math
from collections import deque

import cv2
import numpy as np

from slung_vision.errors import SlungVisionError
from slung_vision.stabilise import CameraMotion
from slung_vision.tracking.config import FrameMeasurement, TrackerConfig
from slung_vision.tracking.detectors import (
    RING_TOUCH_FRACTION,
    Blob,
    BlobDetector,
    Detector,
    TemplateMatcher,
    make_detector,
)
from slung_vision.tracking.imaging import (
    ZONE_REGION,
    ZONE_RING,
    components,
    disk,
    parabola_peak,
    sample_grid,
    upsample,
)

#: Coverage of an edge pixel above which the load reaches (maybe is cut by) the edge [-].
EDGE_COVERAGE: float = 0.5

#: Areas (and rectangularities) of the last confident frames the area (and shape)
#: gate also compares a candidate with [-]: a load whose appearance changes across
#: the swing (a shadow over one side, a see-through top) has each side's in its own
#: history (docs/vision.md, "Appearance that changes across the swing").
AREA_HISTORY_FRAMES: int = 300


class FrameTracker:
    """Track the load through the frames of one video, one frame at a time.

    Parameters
    ----------
    config : TrackerConfig
        Detection, geometry and gates.

    Notes
    -----
    The tracker keeps state between frames (reference area, radius and shape, the last
    positions), so one instance follows one video from its first frame.
    """

    def __init__(self, config: TrackerConfig) -> None:
        self.config = config
        self._detector: Detector = make_detector(config.detection)
        self._kernels: dict[tuple[str, int], np.ndarray] = {}
        self.reference_area_px: float = config.expected_area_px or math.nan
        self.reference_radius_px: float = config.expected_radius_px or math.nan
        self.reference_rectangularity: float = math.nan
        self._log_areas: deque[float] = deque(maxlen=AREA_HISTORY_FRAMES)
        self._shapes: deque[float] = deque(maxlen=AREA_HISTORY_FRAMES)
        self._last_log_area = math.nan   # of the last tracked frame (NaN after a loss)
        self._reference_scale = 0
        # Last good (u, v) in reference coordinates, consecutive.
        self._history: list[tuple[float, float]] = []
        self._camera: CameraMotion | None = None
        self._frame_size: tuple[int, int] | None = None
        self._region: tuple[int, int, int, int] = (0, 0, 0, 0)
        #: True when the last frame had a candidate too close to the frame's or region's
        #: edge to be measured (the load is maybe cut by it).
        self.candidate_at_edge = False

    # -- public -------------------------------------------------------------------

    def reconfigure(self, config: TrackerConfig) -> None:
        """Change the thresholds and gates while tracking; the track and references stay.

        Structural settings (detector kind, opening, margin, region) must not change.
        """
        old = self.config
        structural = ('opening_px', 'edge_margin_px', 'roi', 'camera_view')
        if type(config.detection) is not type(old.detection) \
                or any(getattr(config, name) != getattr(old, name) for name in structural):
            raise SlungVisionError('only thresholds and gates can change while tracking')
        if config.detection != old.detection:
            self._detector = make_detector(config.detection)
        self.config = config

    def analyse(self, image: np.ndarray, frame_index: int = 0, time_s: float = math.nan,
                camera: CameraMotion | None = None) -> FrameMeasurement:
        """Measure the load in one frame.

        With the camera's motion given, the load is found in the frame as it is and
        its centroid (and so the angle, against the pivot of the reference frame) is
        reported in the reference frame's coordinates.

        Parameters
        ----------
        image : numpy.ndarray
            BGR frame, shape (height, width, 3), uint8 (a grey (height, width) frame is
            accepted too).
        frame_index : int
            Index of the frame [-].
        time_s : float
            Time of the frame [s].
        camera : CameraMotion or None
            The camera's motion against the reference frame (None: the reference's).

        Returns
        -------
        FrameMeasurement
            NaN angle and centroid and confidence 0 when the load is not found.
        """
        image = self._check_frame(image)
        self.candidate_at_edge = False
        self._camera = None if camera is None or camera.negligible else camera
        if isinstance(self._detector, BlobDetector):
            self._detector.follow_camera(self._camera)
            self._detector.begin_frame(image)
        blob, confidence = self._find(image)
        if blob is None or confidence < self.config.min_confidence:
            self._history.clear()
            self._last_log_area = math.nan
            return FrameMeasurement.lost_frame(frame_index, time_s)
        u_ref, v_ref = self._to_reference(blob.u_px, blob.v_px)
        self._history = [*self._history, (u_ref, v_ref)][-2:]
        self._update_reference(blob, confidence)
        angle = self._angle(blob.u_px, blob.v_px)
        axial = self.config.axial
        return FrameMeasurement(
            frame_index=frame_index, time_s=time_s,
            swing_angle_rad=angle if axial else math.nan,
            trailing_angle_rad=math.nan if axial else angle,
            centroid_u_px=u_ref, centroid_v_px=v_ref,
            confidence=float(confidence), area_px=blob.area_px)

    # -- geometry -----------------------------------------------------------------

    def _to_reference(self, u_px: float, v_px: float) -> tuple[float, float]:
        """A pixel of the frame in the reference frame's coordinates [px]."""
        return (u_px, v_px) if self._camera is None else self._camera.to_reference(u_px, v_px)

    def _to_frame(self, u_px: float, v_px: float) -> tuple[float, float]:
        """A pixel of the reference frame in this frame's coordinates [px]."""
        return (u_px, v_px) if self._camera is None else self._camera.to_frame(u_px, v_px)

    def _pivot_offset(self, u_px: float, v_px: float) -> tuple[float, float] | None:
        """(du, dv) from the pivot to a pixel of the frame, in the reference frame's
        coordinates (where the pivot is given) [px], or None when the pivot is unknown."""
        if not self.config.pivot_known:
            return None
        u_px, v_px = self._to_reference(u_px, v_px)
        return u_px - self.config.pivot_u_px, v_px - self.config.pivot_v_px

    def _angle(self, u_px: float, v_px: float) -> float:
        offset = self._pivot_offset(u_px, v_px)
        return math.nan if offset is None else self.config.angle_sign * math.atan2(*offset)

    def _radius(self, u_px: float, v_px: float) -> float:
        offset = self._pivot_offset(u_px, v_px)
        return math.nan if offset is None else math.hypot(*offset)

    def _check_frame(self, image: np.ndarray) -> np.ndarray:
        if not isinstance(image, np.ndarray) or image.dtype != np.uint8 or image.ndim not in (2, 3):
            raise SlungVisionError(
                f'frame must be a uint8 image array, got {type(image).__name__} '
                f'{getattr(image, "dtype", "")} {getattr(image, "shape", "")}')
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        height, width = image.shape[:2]
        if self._frame_size is None:
            self._frame_size = (width, height)
            self._region = self._clip_region(width, height)
        elif self._frame_size != (width, height):
            raise SlungVisionError(
                f'frame {width}x{height} px differs from the first frame '
                f'{self._frame_size[0]}x{self._frame_size[1]} px')
        return image

    def _clip_region(self, width: int, height: int) -> tuple[int, int, int, int]:
        if self.config.roi is None:
            return 0, 0, width, height
        x, y, w, h = (int(v) for v in self.config.roi)
        if x + w > width or y + h > height:
            raise SlungVisionError(
                f'roi={self.config.roi!r} reaches outside the {width}x{height} px frame')
        return x, y, x + w, y + h

    def _search_window(self) -> tuple[int, int, int, int]:
        """The window to search first: around the prediction when tracking, else the region."""
        x0, y0, x1, y1 = self._region
        if not self._history or not math.isfinite(self.reference_area_px):
            return self._region
        u, v = self._predict()
        size = self._load_size_px()
        motion = self._last_motion_px()
        # Half a diagonal holds the blob about its centre; the motion covers the
        # prediction's error (its acceleration), the margin the edge-aware centroid.
        half = math.ceil(0.75 * size + 2.0 * motion + self.config.edge_margin_px + 8)
        return (max(x0, int(u) - half), max(y0, int(v) - half),
                min(x1, int(u) + half + 1), min(y1, int(v) + half + 1))

    def _last_motion_px(self) -> float:
        """How far the load moved between the last two tracked frames (0 with fewer) [px]."""
        if len(self._history) < 2:
            return 0.0
        (u0, v0), (u1, v1) = self._history
        return math.hypot(u1 - u0, v1 - v0)

    def _load_size_px(self, unknown: float = math.nan) -> float:
        """Side of a square of the reference area [px]; ``unknown`` before the first detection."""
        if not math.isfinite(self.reference_area_px):
            return unknown
        return math.sqrt(self.reference_area_px)

    def _predict(self) -> tuple[float, float]:
        """The load's next position in this frame's coordinates (constant velocity in
        the reference frame's) [px]."""
        if len(self._history) == 2:
            (u0, v0), (u1, v1) = self._history
            return self._to_frame(2.0 * u1 - u0, 2.0 * v1 - v0)
        return self._to_frame(*self._history[-1])

    # -- search -------------------------------------------------------------------

    def _find(self, image: np.ndarray) -> tuple[Blob | None, float]:
        window = self._search_window()
        found = self._find_in(image, window, window != self._region)
        if found[0] is None and window != self._region:
            # Lost in the window (or cut by its edge): search the whole region again.
            self._history.clear()
            found = self._find_in(image, self._region, False)
        return found

    def _scale(self) -> int:
        """Shrink factor of the candidate search: the measurement is always at full size.

        About 24 px of the load's size per coarse pixel, at most 4; before the load has
        been seen, from the frame size.
        """
        if math.isfinite(self.reference_area_px):
            return int(min(4, max(1, self._load_size_px() // 24)))
        assert self._frame_size is not None   # set by the frame being searched
        width, height = self._frame_size
        return int(min(4, max(1, min(width, height) // 240)))

    def _kernel(self, kind: str, scale: int) -> np.ndarray:
        """Structuring elements on the coarse grid of ``scale`` (cached)."""
        key = (kind, scale)
        if key not in self._kernels:
            # The margin in coarse pixels, plus one for the nearest-neighbour upsampling.
            margin = self.config.edge_margin_px if scale == 1 \
                else math.ceil(self.config.edge_margin_px / scale) + 1
            if kind == 'open':   # asked for only when opening_px > 1
                self._kernels[key] = disk(max(3, round(self.config.opening_px / scale) | 1))
            elif kind == 'region':
                self._kernels[key] = disk(2 * margin + 1)
            elif kind == 'ring':
                # Holds the region's disk (the zones are nested; see _measure).
                width = 3 if scale == 1 else 2
                self._kernels[key] = np.maximum(disk(2 * (margin + width) + 1),
                                                np.pad(disk(2 * margin + 1), width))
            else:   # 'core' and 'thin'
                self._kernels[key] = disk(3)
        return self._kernels[key]

    def _find_in(self, image: np.ndarray, window: tuple[int, int, int, int],
                 is_subwindow: bool) -> tuple[Blob | None, float]:
        if isinstance(self._detector, TemplateMatcher):
            return self._find_template(image, window, self._detector)
        scale = self._scale()
        x0, y0, x1, y1 = window
        # Whole coarse pixels only.
        x1 = x0 + (x1 - x0) // scale * scale
        y1 = y0 + (y1 - y0) // scale * scale
        if x1 - x0 < 4 * scale or y1 - y0 < 4 * scale:
            return None, 0.0
        # Every scale-th pixel (at the centre of its block): this grid only tells the
        # blobs apart; the measurement is at full size. Sampling is 4x cheaper than
        # area averaging and the load's contrast does not need the averaging.
        bgr = sample_grid(image[y0:y1, x0:x1], scale) if scale > 1 else image[y0:y1, x0:x1]
        mask = self._detector.coarse_mask(bgr, x0, y0, scale)
        if self.config.opening_px > 1:
            # Cut the sling and thin clutter off the blobs before they are told apart.
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, self._kernel('open', scale))
        count, labels, stats, _ = components(mask)
        height_c, width_c = mask.shape
        edge = math.ceil((self.config.edge_margin_px + 1) / scale) + (1 if scale > 1 else 0)
        best: Blob | None = None
        best_confidence = 0.0
        best_cost = math.inf
        for label in range(1, count):
            left, top, width, height, area = stats[label].tolist()
            if not self._area_possible(area * scale * scale):
                continue
            # The edge-aware centroid needs the blob and its margin inside the window.
            if left < edge or top < edge or left + width > width_c - edge \
                    or top + height > height_c - edge:
                if is_subwindow:
                    return None, 0.0   # at the search window's edge: look at the whole region
                # At the frame's or region's edge: measured only if the load does not
                # reach the edge (a load cut by it would have a biased centroid).
                blob = self._measure(image, labels, label, (left, top, width, height, area),
                                     x0, y0, scale, near_edge=True)
                if blob is None:
                    self.candidate_at_edge = True
                    continue
            else:
                blob = self._measure(image, labels, label, (left, top, width, height, area),
                                     x0, y0, scale)
            if blob is None:
                continue
            confidence, cost = self._score(blob, self._detector.min_contrast)
            if confidence > 0.0 and cost < best_cost:
                best, best_confidence, best_cost = blob, confidence, cost
        return best, best_confidence

    def _area_possible(self, area: float) -> bool:
        config = self.config
        if area < 0.5 * config.min_area_px:
            return False
        if config.max_area_px and area > 2.0 * config.max_area_px:
            return False
        if math.isfinite(self.reference_area_px):
            # The opened binary area is within a wide factor of the weighted area.
            widened = math.log(2.0 * (1.0 + config.area_tolerance))
            if self._area_change(area) >= widened:
                return False
        return True

    def _area_change(self, area_px: float) -> float:
        """|log| of the area's ratio to the nearest of: the running reference, the last
        tracked frame's area and the areas of the last confident frames [-]."""
        log_area = math.log(max(area_px, 1e-9))
        change = abs(log_area - math.log(self.reference_area_px))
        if math.isfinite(self._last_log_area):
            change = min(change, abs(log_area - self._last_log_area))
        if self._log_areas:
            change = min(change, float(np.min(np.abs(np.fromiter(self._log_areas, float)
                                                     - log_area))))
        return change

    def _measure(self, image: np.ndarray, labels: np.ndarray, label: int,
                 box: tuple[int, int, int, int, int], x0: int, y0: int, scale: int,
                 near_edge: bool = False) -> Blob | None:
        """Measure one coarse component at full resolution, on its own sub-window.

        Parameters
        ----------
        image : numpy.ndarray
            The BGR frame, shape (height, width, 3).
        labels : numpy.ndarray
            int32 component labels of the search window's coarse grid.
        label : int
            The component's label.
        box : tuple of int
            The component's (left, top, width, height, area) on the coarse grid
            [coarse px, coarse px^2].
        x0, y0 : int
            The search window's top-left corner in the frame [px].
        scale : int
            The coarse grid's step [px].
        near_edge : bool
            The component is near the search window's edge: None is returned when the
            load (more than a quarter covered, sling aside) reaches the window's edge.
        """
        left, top, width, height, area = box
        pad = math.ceil((self.config.edge_margin_px + scale + 4) / scale)
        height_c, width_c = labels.shape
        cx0, cy0 = max(0, left - pad), max(0, top - pad)
        cx1, cy1 = min(width_c, left + width + pad), min(height_c, top + height + pad)
        component_c = (labels[cy0:cy1, cx0:cx1] == label).view(np.uint8)
        contours, _ = cv2.findContours(component_c, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        contour = max(contours, key=cv2.contourArea)
        (_, _), (side_a, side_b), _ = cv2.minAreaRect(contour)
        # The sub-window holds the whole component: its area is the component's.
        rectangularity = min(1.0, area / max(side_a * side_b, 1.0))
        # Ring, region (component + margin) and core on the coarse grid. They are nested
        # (the ring's disk holds the region's), so their 0/1 masks add up to the zone
        # codes 1 (ring), 2 (region), 3 (core); one nearest-neighbour upsampling brings
        # them to full size.
        core_c = cv2.erode(component_c, self._kernel('core', scale))
        if not cv2.countNonZero(core_c):
            core_c = component_c
        zones: np.ndarray = cv2.dilate(component_c, self._kernel('ring', scale))
        zones += cv2.dilate(component_c, self._kernel('region', scale))
        zones += core_c
        if scale > 1:
            zones = upsample(zones, scale)
        fx0, fy0 = x0 + cx0 * scale, y0 + cy0 * scale
        sub_height, sub_width = zones.shape
        bgr = image[fy0:fy0 + sub_height, fx0:fx0 + sub_width]
        assert isinstance(self._detector, BlobDetector)   # _find_in matches templates itself
        signal = self._detector.signal(bgr, fx0, fy0)
        result = self._detector.coverage(bgr, signal, fx0, fy0, zones)
        if result is None:
            return None
        coverage, contrast = result
        # Covered more than half, 0/255. (The stubs want an array as src2, not a scalar.)
        half = cv2.compare(coverage, 0.5, cv2.CMP_GT)   # type: ignore[call-overload]
        region = cv2.compare(zones, ZONE_REGION, cv2.CMP_GE)   # type: ignore[call-overload]
        ring = cv2.compare(zones, ZONE_RING, cv2.CMP_EQ)   # type: ignore[call-overload]
        removed = self._sling_stub(half)
        if removed is not None:
            # Keep the sling's stub (and its anti-aliased fringe) out of the centroid: it
            # joins one side of the box only, so it would pull the centroid toward the pivot.
            region = cv2.subtract(region, removed)
            ring = cv2.subtract(ring, removed)
        # Isolation: something as dark (bright, coloured) as the load on the ring around
        # it, beyond the sling's crossing, may also reach into the region and bias the
        # centroid (a hand closing in): it lowers the confidence.
        ring_count = cv2.countNonZero(ring)
        touched = cv2.countNonZero(cv2.bitwise_and(half, ring)) / ring_count if ring_count else 0.0
        isolation = max(0.0, 1.0 - touched / RING_TOUCH_FRACTION)
        # The coverage on the region, zero elsewhere (copyTo zero-fills a new array).
        moments = cv2.moments(cv2.copyTo(coverage, region))
        if moments['m00'] <= 0.0:
            return None
        u_px, v_px = fx0 + moments['m10'] / moments['m00'], fy0 + moments['m01'] / moments['m00']
        if self._reaches_region_edge(coverage, fx0, fy0, scale, u_px, v_px):
            return None
        return Blob(u_px=u_px, v_px=v_px,
                     area_px=float(moments['m00']), rectangularity=rectangularity,
                     contrast=contrast, scale=scale, isolation=isolation)

    def _reaches_region_edge(self, coverage: np.ndarray, fx0: int, fy0: int, scale: int,
                             u_px: float, v_px: float) -> bool:
        """Whether the load (coverage above EDGE_COVERAGE) covers a pixel of a side of its
        sub-window at (fx0, fy0) that lies on the frame's or region's edge (within the
        coarse grid's step, which may leave the last pixels out). Pixels within 3 px of
        the line from the centroid (u, v) to the pivot are the sling's."""
        rx0, ry0, rx1, ry1 = self._region
        sub_h, sub_w = coverage.shape
        on_edge = (fx0 - rx0 < scale, fy0 - ry0 < scale, rx1 - (fx0 + sub_w) < scale,
                   ry1 - (fy0 + sub_h) < scale)
        if not any(on_edge):
            return False
        rows, cols = np.nonzero(coverage > EDGE_COVERAGE)
        edge = ((on_edge[0] & (cols == 0)) | (on_edge[1] & (rows == 0))
                | (on_edge[2] & (cols == sub_w - 1)) | (on_edge[3] & (rows == sub_h - 1)))
        if not np.any(edge):
            return False
        offset = self._pivot_offset(u_px, v_px)
        if offset is None:
            return True
        du, dv = -offset[0], -offset[1]          # toward the pivot
        norm = math.hypot(du, dv) or 1.0
        x = cols[edge] + fx0 - u_px
        y = rows[edge] + fy0 - v_px
        across = np.abs(x * dv - y * du) / norm
        toward = (x * du + y * dv) > 0.0
        return bool(np.any(~(toward & (across <= 3.0))))

    def _sling_stub(self, half: np.ndarray) -> np.ndarray | None:
        """Mask (0/255, dilated by the anti-aliased fringe) of what an opening at full size
        cuts off the half-covered pixels ``half`` (0/255) and that runs out of the
        sub-window or is large: the sling. The slivers the opening cuts off the corners
        stay in, since they are symmetric about the centre."""
        opening = self.config.opening_px
        if opening <= 1:
            return None
        thin = cv2.subtract(half, cv2.morphologyEx(half, cv2.MORPH_OPEN, self._kernel('open', 1)))
        sub_h, sub_w = thin.shape
        # Most frames have only small pieces clear of the edge (corner slivers, noise). A
        # piece has at most its box's pixels, so the boxes of the pieces' outer contours
        # tell that at a third of the cost of labelling the pixels.
        contours, _ = cv2.findContours(thin, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        def sling_like(x: int, y: int, w: int, h: int, size: int) -> bool:
            # Large, or running out of the sub-window: the sling (or clutter crossing it).
            return size > 2 * opening or x == 0 or y == 0 or x + w == sub_w or y + h == sub_h

        if not any(sling_like(x, y, w, h, w * h) for x, y, w, h in map(cv2.boundingRect, contours)):
            return None
        _, piece_labels, piece_stats, _ = components(thin)
        removed = None
        for piece, (x, y, w, h, area) in enumerate(piece_stats.tolist()[1:], start=1):
            if sling_like(x, y, w, h, area):
                if removed is None:
                    removed = np.zeros_like(thin)
                # Within the piece's box only: the pieces are few and small.
                box = (slice(y, y + h), slice(x, x + w))
                removed[box][piece_labels[box] == piece] = 255
        return None if removed is None else cv2.dilate(removed, self._kernel('thin', 1))

    def _find_template(self, image: np.ndarray, window: tuple[int, int, int, int],
                       matcher: TemplateMatcher) -> tuple[Blob | None, float]:
        template = matcher.image
        t_height, t_width = template.shape
        x0, y0, x1, y1 = window
        # The window must hold the template wherever its centre may be.
        x0, y0 = max(0, x0 - t_width // 2), max(0, y0 - t_height // 2)
        x1 = min(image.shape[1], x1 + t_width // 2)
        y1 = min(image.shape[0], y1 + t_height // 2)
        if x1 - x0 < t_width + 2 or y1 - y0 < t_height + 2:
            return None, 0.0
        gray = cv2.cvtColor(image[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
        scores = cv2.matchTemplate(gray, template, cv2.TM_CCOEFF_NORMED)
        _, score, _, (px, py) = cv2.minMaxLoc(scores)
        if not math.isfinite(score) or score < matcher.spec.min_score:
            return None, 0.0
        if px in (0, scores.shape[1] - 1) or py in (0, scores.shape[0] - 1):
            return None, 0.0   # best match at the edge: the load may be cut off
        du = parabola_peak(scores[py, px - 1], scores[py, px], scores[py, px + 1])
        dv = parabola_peak(scores[py - 1, px], scores[py, px], scores[py + 1, px])
        blob = Blob(u_px=x0 + px + du + 0.5 * (t_width - 1),
                     v_px=y0 + py + dv + 0.5 * (t_height - 1),
                     area_px=float(t_width * t_height), rectangularity=1.0, contrast=math.inf)
        confidence = float(score) * self._radius_factor(blob)
        if self._history and self._jump_px(blob) > self._max_jump_px():
            return None, 0.0
        return blob, confidence

    # -- gates and confidence -----------------------------------------------------

    def _max_jump_px(self) -> float:
        if self.config.max_jump_px > 0.0:
            return self.config.max_jump_px
        return self._load_size_px(unknown=20.0) + 2.0 * self._last_motion_px() + 3.0

    def _jump_px(self, blob: Blob) -> float:
        u, v = self._predict()
        return math.hypot(blob.u_px - u, blob.v_px - v)

    def _radius_factor(self, blob: Blob) -> float:
        tolerance = self.config.radius_tolerance
        if tolerance <= 0.0 or not math.isfinite(self.reference_radius_px):
            return 1.0
        change = abs(self._radius(blob.u_px, blob.v_px) / self.reference_radius_px - 1.0)
        return max(0.0, _tolerance_factor(change, tolerance))

    def _score(self, blob: Blob, min_contrast: float) -> tuple[float, float]:
        """Confidence of a candidate and a cost to rank candidates (lower is better)."""
        config = self.config
        if blob.area_px < config.min_area_px or (
                config.max_area_px and blob.area_px > config.max_area_px):
            return 0.0, math.inf
        factors = []
        if math.isfinite(self.reference_area_px):
            factors.append(_tolerance_factor(self._area_change(blob.area_px),
                                             math.log1p(config.area_tolerance)))
        if math.isfinite(self.reference_rectangularity) and blob.scale == self._reference_scale:
            change = abs(blob.rectangularity - self.reference_rectangularity)
            if self._shapes:
                change = min(change, float(np.min(np.abs(np.fromiter(self._shapes, float)
                                                         - blob.rectangularity))))
            factors.append(_tolerance_factor(change, config.shape_tolerance))
        factors.append(min(1.0, (blob.contrast - min_contrast) / max(min_contrast, 1e-9)))
        factors.append(self._radius_factor(blob))
        factors.append(blob.isolation)
        confidence = math.prod(min(1.0, max(0.0, factor)) for factor in factors)
        if min(factors) <= 0.0:
            return 0.0, math.inf
        if self._history:
            jump = self._jump_px(blob)
            if jump > self._max_jump_px():
                return 0.0, math.inf
            return confidence, jump
        # Acquisition: the strongest contrast (clutter is rarely as dark or as bright as
        # the load), then the largest.
        return confidence, -confidence * min(blob.contrast, 1e6) - 1e-9 * blob.area_px

    def _update_reference(self, blob: Blob, confidence: float) -> None:
        weight = self.config.reference_update
        radius = self._radius(blob.u_px, blob.v_px)
        self._last_log_area = math.log(max(blob.area_px, 1e-9))
        if blob.scale != self._reference_scale:
            # Rectangularity is measured on the coarse grid: a new grid, a new reference.
            self.reference_rectangularity = blob.rectangularity
            self._reference_scale = blob.scale
            self._shapes.clear()
        if not math.isfinite(self.reference_area_px):
            self.reference_area_px = blob.area_px
            if not math.isfinite(self.reference_radius_px):
                self.reference_radius_px = radius
            return
        if not math.isfinite(self.reference_radius_px):
            self.reference_radius_px = radius
        if confidence < 0.5:
            return  # only confident frames move the reference
        self._log_areas.append(self._last_log_area)
        self._shapes.append(blob.rectangularity)
        self.reference_area_px += weight * (blob.area_px - self.reference_area_px)
        self.reference_rectangularity += weight * (
            blob.rectangularity - self.reference_rectangularity)
        if math.isfinite(radius):
            self.reference_radius_px += weight * (radius - self.reference_radius_px)



def _tolerance_factor(change: float, tolerance: float) -> float:
    """Confidence factor of a change against its tolerance: 1 - (change / tolerance)^2."""
    return 1.0 - (change / tolerance) ** 2
