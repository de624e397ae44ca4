"""``detector: auto``: find the load by what makes it the load, then pick its detector.

Pure numpy/OpenCV; no rclpy. :func:`survey_motion` learns where things move from
frames spread over the video (a brightness-normalised median background), and
:func:`choose_detection` picks the moving blob that swings like a pendulum about the
pivot, learns its appearance and keeps the detector that finds it best. How it decides
is in docs/vision.md ("How auto decides").
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import cv2
import numpy as np

from slung_vision.errors import RefusedToGuess
from slung_vision.stabilise import CameraStabiliser, align_to_reference
from slung_vision.survey import (
    MIN_SUPPORT_FRACTION,
    SURVEY_FRAMES,
    MotionSurvey,
    MovingBlob,
    moving_blobs,
    normalised_median,
)
from slung_vision.tracking import (
    BackgroundDetection,
    Detection,
    FrameTracker,
    HsvDetection,
    ThresholdDetection,
    TrackerConfig,
)
from slung_vision.video import Frame, percentile_stack, sample_frames

#: The same for a coloured blob, when no survey found a pendulum with the share above
#: [-]: a strongly coloured load seen in few frames (hidden by people, out of view most
#: of the time) is still considered, colour being specific enough.
MIN_COLOURED_SUPPORT_FRACTION: float = 0.1

#: A detector within this share of the best one's score is as good (then the faster
#: or more specific one, in the order of :data:`PREFERENCE`, is taken) [-].
SCORE_SLACK: float = 0.05

#: ``auto`` never chooses a detector whose score (or, for a load at rest, whose
#: confidence in the median view) is below this [-]: it refuses instead
#: (:class:`~slung_vision.errors.RefusedToGuess`). A score of 0.5 is a detector that
#: finds the load where it moved in at most half more samples than it finds something
#: off the load's arc.
MIN_AUTO_SCORE: float = 0.5

#: What a refusal of ``auto`` suggests.
GIVE_DETECTOR = ('check the pivot, or give the detector and its settings '
                 '(--detector threshold|hsv|background|template)')


def survey_motion(path: str | Path, min_area_px: float, sample_count: int = SURVEY_FRAMES,
                  pivot_u_px: float = math.nan, pivot_v_px: float = math.nan,
                  stabiliser: CameraStabiliser | None = None) -> MotionSurvey:
    """Learn the background and the moving blobs of each of ``sample_count`` sampled frames.

    Each frame is scaled to a common global brightness (flicker, auto-exposure). A
    median holds the load where it stays more than half of the time (a "ghost" beside
    the real load), so two grey backgrounds are tried: the 75th percentile, against
    which a load darker than the background stands out (``B - I``), and the 25th, for
    a brighter one (``I - B``), and the 25th of the HSV saturation, for a load more
    colourful than its surroundings; the one whose pendulum-like blob differs more from
    its ring in the frame itself (a ghost does not) is kept, the saturation one first
    when its blob is coloured. (Per colour channel, a load
    dark in one channel and bright in another leaves ghosts in both.) A pixel
    counts as moving above ``max(15, 5 x the robust scale)`` of the difference. Blobs
    (after an opening of :data:`SURVEY_OPENING_PX`) are kept when their area is at least
    ``min_area_px``, at most a quarter of the frame, and their rectangularity at least
    :data:`MIN_RECTANGULARITY`. The survey runs on a grid shrunk to about 240 px.

    With a ``stabiliser`` (whose reference is the video's first frame), it first
    decides whether the camera's motion can be followed (:meth:`CameraStabiliser.check`)
    and, if so, aligns each sample to the reference: the survey's background, blobs
    and pivot are then in the reference frame's coordinates, where a stabilised
    tracker measures.
    """
    frames = sample_frames(path, sample_count)
    if stabiliser is not None:
        stabiliser.check([f.image for f in frames])
        if stabiliser.available:
            frames = [Frame(f.index, f.time_s,
                            align_to_reference(f.image, stabiliser.estimate(f.image)))
                      for f in frames]
            stabiliser.reset()
    greys = [cv2.cvtColor(f.image, cv2.COLOR_BGR2GRAY) for f in frames]
    height, width = greys[0].shape
    scale = max(1, min(width, height) // 240)
    size = (width // scale, height // scale)
    # The gains from the survey grid (a full-size median costs more than the tracking
    # of a short video); the median view at full size from the normalised frames.
    _, gains = normalised_median([cv2.resize(g, size, interpolation=cv2.INTER_AREA)
                                  for g in greys])
    normalised = np.stack([cv2.convertScaleAbs(g, alpha=1.0 / max(float(k), 1e-6))
                           for g, k in zip(greys, gains)])
    small = np.stack([cv2.resize(g, size, interpolation=cv2.INTER_AREA) for g in normalised])
    saturation = np.stack([cv2.cvtColor(cv2.resize(f.image, size, interpolation=cv2.INTER_AREA),
                                        cv2.COLOR_BGR2HSV)[..., 1] for f in frames])
    best: MotionSurvey | None = None
    best_key: tuple[float, float, float] = (-1.0, -1.0, -1.0)
    found_any = False
    passes = (('dark', small, 75.0, 1, MIN_SUPPORT_FRACTION),
              ('bright', small, 25.0, -1, MIN_SUPPORT_FRACTION),
              ('saturated', saturation, 25.0, -1, MIN_SUPPORT_FRACTION),
              ('saturated', saturation, 25.0, -1, MIN_COLOURED_SUPPORT_FRACTION))
    for polarity, stack, percentile, sign, support in passes:
        if support < MIN_SUPPORT_FRACTION and found_any:
            break   # the lower share is for a coloured load nothing else found
        empty = percentile_stack(stack, percentile).astype(np.int16)
        differences = np.clip(sign * (empty[None] - stack.astype(np.int16)), 0, 255)
        noise = max(1.4826 * float(np.median(differences[:, ::2, ::2])), 1.0)
        threshold = max(15.0, 5.0 * noise)
        survey = MotionSurvey(frames, gains, noise, threshold, greys=normalised,
                              differences=differences.astype(np.uint8), scale=scale,
                              polarity=polarity, min_support_fraction=support)
        survey.blobs = [moving_blobs(index, difference > threshold, min_area_px, scale)
                        for index, difference in enumerate(survey.differences)]
        # A real load differs from its ring in the frame itself; a ghost (the median's
        # load where the frame shows the background) does not.
        track = find_pendulum(survey, pivot_u_px, pivot_v_px)
        appearance = learn_appearance(survey, track) if track is not None else None
        if support < MIN_SUPPORT_FRACTION and not (appearance is not None
                                                   and appearance.coloured):
            continue
        found_any = found_any or track is not None
        # A colourful swinging blob is the most specific cue (a saturation ghost needs the
        # load to stay in one place three quarters of the time): it wins when coloured.
        key = (float(polarity == 'saturated' and appearance is not None and appearance.coloured),
               appearance.colour_contrast if appearance is not None else -1.0,
               float(sum(bool(b) for b in survey.blobs)))
        if key > best_key:
            best, best_key = survey, key
    assert best is not None
    return best


@dataclass(frozen=True)
class PendulumTrack:
    """The moving blob that swings like a pendulum: one per sample where it is seen.

    Attributes
    ----------
    pivot_u_px, pivot_v_px : float
        The pivot (given, or a RANSAC circle fit's centre) [px].
    radius_px : float
        Pivot-to-centroid distance [px].
    blobs : tuple of MovingBlob
        The load in each sample where it is seen.
    residual_px : float
        RMS distance of the blobs from the circle [px].
    """

    pivot_u_px: float
    pivot_v_px: float
    radius_px: float
    blobs: tuple[MovingBlob, ...]
    residual_px: float

    @property
    def area_px(self) -> float:
        """Median area of the load's moving blobs [px^2]."""
        return float(np.median([b.area_px for b in self.blobs]))


def _tolerance_px(radius_px: float) -> float:
    return max(3.0, 0.05 * radius_px)


def _on_circle(survey: MotionSurvey, u0: float, v0: float, radius: float) -> list[MovingBlob]:
    """Per sample, the blob closest to the circle, if within its tolerance."""
    chosen = []
    tolerance = _tolerance_px(radius)
    for blobs in survey.blobs:
        near = [(abs(math.hypot(b.u_px - u0, b.v_px - v0) - radius), -b.area_px, i)
                for i, b in enumerate(blobs)]
        near = [n for n in near if n[0] <= tolerance]
        if near:
            chosen.append(blobs[min(near)[2]])
    return chosen


def _circle_through(points: np.ndarray) -> tuple[float, float, float] | None:
    (x1, y1), (x2, y2), (x3, y3) = points
    d = 2.0 * (x1 * (y2 - y3) + x2 * (y3 - y1) + x3 * (y1 - y2))
    if abs(d) < 1e-9:
        return None
    s1, s2, s3 = x1 * x1 + y1 * y1, x2 * x2 + y2 * y2, x3 * x3 + y3 * y3
    u = (s1 * (y2 - y3) + s2 * (y3 - y1) + s3 * (y1 - y2)) / d
    v = (s1 * (x3 - x2) + s2 * (x1 - x3) + s3 * (x2 - x1)) / d
    return u, v, math.hypot(x1 - u, y1 - v)


def find_pendulum(survey: MotionSurvey, pivot_u_px: float = math.nan,
                  pivot_v_px: float = math.nan, seed: int = 0) -> PendulumTrack | None:
    """The moving blob consistent with a pendulum, or None when none is.

    With the pivot given, the radius seen in the most samples (within 5 %, at least
    3 px) wins; without it, a RANSAC circle through blobs of three different samples.
    The blobs must be seen in ``survey.min_support_fraction`` of the samples, of one area
    (within a factor 2 of their median), and spread over at least 2 degrees of arc.
    """
    samples = len(survey.blobs)
    if samples == 0:
        return None
    hypotheses: list[tuple[float, float, float]] = []
    if math.isfinite(pivot_u_px):
        hypotheses = [(pivot_u_px, pivot_v_px, math.hypot(b.u_px - pivot_u_px, b.v_px - pivot_v_px))
                      for blobs in survey.blobs for b in blobs]
    else:
        flat = [b for blobs in survey.blobs for b in blobs]
        rng = np.random.default_rng(seed)
        if len({b.sample for b in flat}) >= 3:
            for _ in range(400):
                picks = rng.choice(len(flat), 3, replace=False)
                if len({flat[i].sample for i in picks}) < 3:
                    continue
                circle = _circle_through(np.array([(flat[i].u_px, flat[i].v_px) for i in picks]))
                if circle is not None and 5.0 < circle[2] < 4.0 * max(survey.greys.shape[1:]):
                    hypotheses.append(circle)
    best: tuple[int, float, tuple[float, float, float], list[MovingBlob]] | None = None
    for u0, v0, radius in hypotheses:
        chosen = _on_circle(survey, u0, v0, radius)
        if not chosen:
            continue
        area = float(np.median([b.area_px for b in chosen]))
        chosen = [b for b in chosen if 0.5 * area <= b.area_px <= 2.0 * area]
        key = (len(chosen), area)
        if best is None or key > (best[0], best[1]):
            best = (len(chosen), area, (u0, v0, radius), chosen)
    if best is None or best[0] < max(3, survey.min_support_fraction * samples):
        return None
    (u0, v0, _), chosen = best[2], best[3]
    radii = np.array([math.hypot(b.u_px - u0, b.v_px - v0) for b in chosen])
    angles = np.degrees(np.arctan2([b.u_px - u0 for b in chosen], [b.v_px - v0 for b in chosen]))
    if np.ptp(angles) < 2.0:
        return None
    radius = float(np.median(radii)) if math.isfinite(pivot_u_px) else float(np.mean(radii))
    return PendulumTrack(u0, v0, radius, tuple(chosen),
                         float(np.sqrt(np.mean((radii - radius) ** 2))))


@dataclass(frozen=True)
class Appearance:
    """What the load looks like against its surroundings, from its moving blobs.

    Attributes
    ----------
    polarity : str
        ``'dark'`` or ``'bright'`` against the ring around it.
    contrast_grey : float
        |load - surroundings| in brightness-normalised grey [grey levels].
    coloured : bool
        More saturated than its surroundings (HSV saturation >= 70, 40 above the ring's,
        value >= 80).
    hsv_lower, hsv_upper : tuple of int
        The colour range learned (hue may wrap through red).
    colour_contrast : float
        Largest |load - surroundings| over B, G and R [levels].
    """

    polarity: str
    contrast_grey: float
    coloured: bool
    hsv_lower: tuple[int, int, int]
    hsv_upper: tuple[int, int, int]
    colour_contrast: float = 0.0


def learn_appearance(survey: MotionSurvey, track: PendulumTrack) -> Appearance:
    """Polarity, contrast and colour range of the load from its blobs' pixels."""
    size = math.sqrt(track.area_px)
    core_radius = max(1, int(0.3 * size))
    ring_inner, ring_outer = int(0.9 * size), int(1.2 * size) + 2
    load_grey, ring_grey, hues, saturations, values, ring_saturations = [], [], [], [], [], []
    colour_contrasts = []
    # The blobs farthest out along the arc: there the median is the background (the load
    # passes quickly), so their pixels are the load's and not a ghost of it.
    def swing(blob: MovingBlob) -> float:
        return abs(math.atan2(blob.u_px - track.pivot_u_px, blob.v_px - track.pivot_v_px))

    outer = sorted(track.blobs, key=swing, reverse=True)[:max(3, min(8, len(track.blobs) // 2))]
    for blob in outer:
        frame = survey.frames[blob.sample]
        gain = max(float(survey.gains[blob.sample]), 1e-6)
        height, width = frame.image.shape[:2]
        u, v = round(blob.u_px), round(blob.v_px)
        x0, y0 = max(0, u - ring_outer), max(0, v - ring_outer)
        x1, y1 = min(width, u + ring_outer + 1), min(height, v + ring_outer + 1)
        patch = frame.image[y0:y1, x0:x1]
        yy, xx = np.mgrid[y0:y1, x0:x1]
        distance = np.hypot(xx - blob.u_px, yy - blob.v_px)
        moving = cv2.resize((survey.differences[blob.sample] > survey.threshold_grey)
                            .astype(np.uint8), (width, height),
                            interpolation=cv2.INTER_NEAREST)[y0:y1, x0:x1] > 0
        core = (distance <= core_radius) & moving
        if np.count_nonzero(core) < 5:
            core = moving & (distance <= 0.7 * size)
        ring = (distance >= ring_inner) & (distance <= ring_outer)
        grey = cv2.cvtColor(patch, cv2.COLOR_BGR2GRAY).astype(np.float32) / gain
        hsv = cv2.cvtColor(patch, cv2.COLOR_BGR2HSV)
        colour_contrasts.append(float(np.max(np.abs(np.median(patch[core], axis=0)
                                                    - np.median(patch[ring], axis=0)))) / gain
                                if np.any(core) and np.any(ring) else 0.0)
        load_grey.append(grey[core])
        ring_grey.append(grey[ring])
        hues.append(hsv[..., 0][core])
        saturations.append(hsv[..., 1][core])
        values.append(hsv[..., 2][core])
        ring_saturations.append(hsv[..., 1][ring])
    load = float(np.median(np.concatenate(load_grey)))
    surroundings = float(np.median(np.concatenate(ring_grey)))
    hue = np.concatenate(hues).astype(float)
    saturation = np.concatenate(saturations).astype(float)
    value = np.concatenate(values).astype(float)
    # Circular median of OpenCV's hue (0..179): about the circular mean.
    angle = hue * (2.0 * math.pi / 180.0)
    centre = math.atan2(np.mean(np.sin(angle)), np.mean(np.cos(angle))) % (2.0 * math.pi)
    centre_hue = centre * 180.0 / (2.0 * math.pi)
    spread = np.abs((hue - centre_hue + 90.0) % 180.0 - 90.0)
    half = float(np.clip(np.percentile(spread, 95) + 6.0, 8.0, 30.0))
    low_s = int(np.clip(0.5 * np.percentile(saturation, 5), 40, 255))
    low_v = int(np.clip(0.5 * np.percentile(value, 5), 30, 255))
    lower = (round(centre_hue - half) % 180, low_s, low_v)
    upper = (round(centre_hue + half) % 180, 255, 255)
    median_s = float(np.median(saturation))
    # Saturation means nothing on dark pixels (noise on a small max(B, G, R)).
    coloured = median_s >= 70.0 and float(np.median(value)) >= 80.0 \
        and median_s - float(np.median(np.concatenate(ring_saturations))) >= 40.0
    return Appearance('dark' if load < surroundings else 'bright', abs(load - surroundings),
                      coloured, lower, upper, float(np.median(colour_contrasts)))


#: Order of preference among equally good detectors: a threshold is the fastest and
#: most precise on a grey load; a colour range is the most specific on a coloured one;
#: the background difference is the fallback that needs neither.
PREFERENCE: tuple[str, ...] = ('hsv', 'threshold', 'background')


@dataclass(frozen=True)
class AutoChoice:
    """What ``detector: auto`` chose and why.

    Attributes
    ----------
    detection : Detection
        The detection to track with.
    name : str
        Short name, e.g. ``'threshold (dark, Otsu)'``.
    reason : str
        One line: what the survey found and why this detector.
    scores : dict
        Each candidate's score on the sampled frames (found where the motion was, minus
        found where nothing moved) [-].
    expected_radius_px : float
        Pivot-to-centroid distance from the motion (0 when no pendulum was found) [px].
    track : PendulumTrack or None
        The pendulum-like moving blob.
    """

    detection: Detection
    name: str
    reason: str
    scores: dict[str, float]
    expected_radius_px: float
    track: PendulumTrack | None


def _describe(kind: str, detection: Detection) -> str:
    if isinstance(detection, ThresholdDetection):
        return f'threshold ({detection.polarity}, Otsu)'
    if isinstance(detection, HsvDetection):
        return f'hsv {detection.lower}..{detection.upper}'
    if not isinstance(detection, BackgroundDetection):
        return kind
    return (f'background ({detection.load_polarity} load: percentile '
            f'{detection.empty_view_percentile:.0f} of the sampled frames, difference '
            f'{detection.difference_threshold:.0f})')


def _score(config: TrackerConfig, survey: MotionSurvey, track: PendulumTrack) -> float:
    """Share of the samples where the detector finds the load where it moved, minus the
    share of the samples without a moving blob where it finds something off the load's
    arc (a static patch, clutter) [-]."""
    tolerance = max(4.0, 0.75 * math.sqrt(track.area_px))
    by_sample = {b.sample: b for b in track.blobs if not b.at_edge}
    cut = {b.sample for b in track.blobs if b.at_edge}
    if not by_sample:
        return 0.0

    def angle_deg(u: float, v: float) -> float:
        return math.degrees(math.atan2(u - track.pivot_u_px, v - track.pivot_v_px))

    arc = [angle_deg(b.u_px, b.v_px) for b in track.blobs]
    low, high = min(arc) - 3.0, max(arc) + 3.0
    # At most 12 samples each way keep the evaluation cheap.
    with_load = list(by_sample)[:: max(1, len(by_sample) // 12)]
    without = [k for k in range(len(survey.frames)) if k not in by_sample and k not in cut][:12]
    hits = 0
    for k in with_load:
        m = FrameTracker(config).analyse(survey.frames[k].image)
        blob = by_sample[k]
        if not m.lost and math.hypot(m.centroid_u_px - blob.u_px,
                                     m.centroid_v_px - blob.v_px) <= tolerance:
            hits += 1
    false = 0
    for k in without:
        m = FrameTracker(config).analyse(survey.frames[k].image)
        false += not m.lost and not low <= angle_deg(m.centroid_u_px, m.centroid_v_px) <= high
    return hits / len(with_load) - (false / len(without) if without else 0.0)


def choose_detection(survey: MotionSurvey, base: TrackerConfig) -> AutoChoice:
    """Pick the load's detector from the survey (see docs/vision.md, "How auto decides").

    Parameters
    ----------
    survey : MotionSurvey
        From :func:`survey_motion`.
    base : TrackerConfig
        The gates and geometry to track with (its detection is replaced); a NaN pivot
        means the pivot is to be calibrated, so a circle is fitted to the motion.
    """
    track = find_pendulum(survey, base.pivot_u_px, base.pivot_v_px)
    if track is None:
        return _at_rest_choice(survey, base)
    appearance = learn_appearance(survey, track)
    candidates: dict[str, Detection] = {
        'threshold': ThresholdDetection(polarity=appearance.polarity,
                                        min_contrast=float(np.clip(0.4 * appearance.contrast_grey,
                                                                   8.0, 25.0))),
        'background': BackgroundDetection(
            background_image=survey.background_for(appearance.polarity),
            load_polarity=appearance.polarity,
            difference_threshold=float(np.clip(0.5 * appearance.contrast_grey,
                                               max(12.0, 4.0 * survey.noise_grey), 40.0))),
    }
    if appearance.coloured:
        candidates['hsv'] = HsvDetection(lower=appearance.hsv_lower, upper=appearance.hsv_upper)
    pivot = (base.pivot_u_px, base.pivot_v_px) if base.pivot_known \
        else (track.pivot_u_px, track.pivot_v_px)
    scores = {}
    for kind, detection in candidates.items():
        config = replace(base, detection=detection, pivot_u_px=pivot[0], pivot_v_px=pivot[1],
                         expected_radius_px=track.radius_px)
        scores[kind] = _score(config, survey, track)
    best = max(scores.values())
    seen = len(track.blobs)
    origin = ('pivot' if base.pivot_known
              else 'centre of a rough circle fit (the pivot is calibrated next)')
    found = (f'a {appearance.polarity}{" coloured" if appearance.coloured else ""} blob of '
             f'{track.area_px:.0f} px^2 swings at {track.radius_px:.1f} px from the '
             f'{origin} in {seen} of {len(survey.frames)} sampled frames (contrast '
             f'{appearance.contrast_grey:.0f} grey levels); scores '
             + ', '.join(f'{k} {v:.2f}' for k, v in scores.items()))
    if best < MIN_AUTO_SCORE:
        raise RefusedToGuess(
            f'detector auto found nothing it can track like a pendulum: {found}, all below '
            f'the floor {MIN_AUTO_SCORE}; {GIVE_DETECTOR}')
    kind = next(k for k in PREFERENCE if k in scores and scores[k] >= best - SCORE_SLACK)
    detection = candidates[kind]
    reason = (found + f'; {kind} is the first of {"/".join(PREFERENCE)} within {SCORE_SLACK} '
              'of the best')
    return AutoChoice(detection, _describe(kind, detection), reason, scores, track.radius_px, track)


def _at_rest_choice(survey: MotionSurvey, base: TrackerConfig) -> AutoChoice:
    """Nothing swings: a threshold of the polarity that finds a blob in the median view."""
    median_view = cv2.cvtColor(survey.background_grey, cv2.COLOR_GRAY2BGR)
    found = {}
    for polarity in ('dark', 'bright'):
        detection = ThresholdDetection(polarity=polarity)
        m = FrameTracker(replace(base, detection=detection)).analyse(median_view)
        found[polarity] = m.confidence
    polarity = max(found, key=lambda p: found[p])
    detection = ThresholdDetection(polarity=polarity)
    moving = survey.moving_fraction
    other = 'bright' if polarity == 'dark' else 'dark'
    if found[polarity] < MIN_AUTO_SCORE:
        raise RefusedToGuess(
            f'detector auto found nothing that moves like a pendulum (moving blobs in '
            f'{moving:.0%} of {len(survey.frames)} sampled frames, none on an arc about the '
            f'pivot in {survey.min_support_fraction:.0%} of them) and no load at rest (a threshold '
            f'finds a blob in the median view with confidence dark {found["dark"]:.2f}, '
            f'bright {found["bright"]:.2f}, below the floor {MIN_AUTO_SCORE}); {GIVE_DETECTOR}')
    reason = (f'nothing in view moves like a pendulum (moving blobs in {moving:.0%} of '
              f'{len(survey.frames)} sampled frames): the load is taken to be at rest; '
              f'threshold {polarity} finds it in the median view with confidence '
              f'{found[polarity]:.2f} (other polarity {found[other]:.2f})')
    return AutoChoice(detection, _describe('threshold', detection), reason,
                      {f'threshold {p}': c for p, c in found.items()}, 0.0, None)
