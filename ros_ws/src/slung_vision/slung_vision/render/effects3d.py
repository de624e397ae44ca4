"""Imaging effects of the 3-D render: motion blur, sensor noise, flicker, camera shake.

Pure numpy/OpenCV; no rclpy. :class:`BodyEffects` says which (all off by default);
:class:`EffectsRenderer` wraps a :class:`~slung_vision.render.body.BodyRenderer` and
renders frame ``k`` of a pose trace: motion blur averages ``blur_subframes`` renders at
times spread evenly over the exposure (``exposure_fraction`` of the frame interval,
centred on the frame time); flicker multiplies the frame by a gain (sinusoidal at
``flicker_hz``, or a fresh random gain each frame with ``flicker_hz`` 0); noise adds
Gaussian grey levels; shake turns the camera by a small rotation that walks (a
mean-reverting random walk about the camera's three axes). Every random draw is
seeded by (``seed``, frame index), so a frame is the same whatever order frames are
made in; the shake walk is drawn once for all frames from ``seed``.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np

from slung_vision.camera.model import CameraPose
from slung_vision.errors import SlungVisionError
from slung_vision.pose.kinematics import BoxPose
from slung_vision.render.body import BodyRenderer

#: Each frame's shake rotation relaxes toward none by this factor per frame.
SHAKE_RETURN_PER_FRAME = 0.9


@dataclass(frozen=True)
class BodyEffects:
    """Imaging effects of the 3-D render (all off by default).

    Attributes
    ----------
    exposure_fraction : float
        Shutter-open fraction of the frame interval, [0, 1]; 0 = no motion blur.
    blur_subframes : int
        Renders averaged over the exposure when it is open (>= 2 for blur).
    noise_std : float
        Gaussian sensor noise [grey levels], >= 0.
    flicker_amplitude : float
        Relative lighting flicker, [0, 0.5].
    flicker_hz : float
        Flicker frequency [Hz]; 0 draws an independent gain each frame.
    shake_deg : float
        Typical camera shake rotation [deg] (stationary standard deviation per axis).
    seed : int
        Seed of noise, random flicker and shake.
    """

    exposure_fraction: float = 0.0
    blur_subframes: int = 5
    noise_std: float = 0.0
    flicker_amplitude: float = 0.0
    flicker_hz: float = 100.0
    shake_deg: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        checks = (('exposure_fraction', 0.0, 1.0), ('noise_std', 0.0, 255.0),
                  ('flicker_amplitude', 0.0, 0.5), ('flicker_hz', 0.0, 1e5),
                  ('shake_deg', 0.0, 10.0))
        for name, low, high in checks:
            value = getattr(self, name)
            if not (math.isfinite(value) and low <= value <= high):
                raise SlungVisionError(f'{name}={value!r} must be in [{low:g}, {high:g}]')
        if int(self.blur_subframes) != self.blur_subframes or not 1 <= self.blur_subframes <= 64:
            raise SlungVisionError(f'blur_subframes={self.blur_subframes!r} must be 1 to 64')


#: No effects.
CLEAN_BODY_EFFECTS = BodyEffects()


class EffectsFrame(NamedTuple):
    """One frame with its effects, and the camera that took it."""

    image: np.ndarray
    camera_pose: CameraPose
    gain: float


def exposure_times_s(time_s: float, frame_interval_s: float, effects: BodyEffects
                     ) -> np.ndarray:
    """The sub-frame times [s] motion blur averages (just ``time_s`` with no blur)."""
    if effects.exposure_fraction <= 0.0 or effects.blur_subframes < 2:
        return np.array([time_s])
    k = effects.blur_subframes
    spread = effects.exposure_fraction * frame_interval_s
    return time_s + ((np.arange(k) + 0.5) / k - 0.5) * spread


class EffectsRenderer:
    """Renders frames of a pose trace through a BodyRenderer with :class:`BodyEffects`."""

    def __init__(self, renderer: BodyRenderer, effects: BodyEffects = CLEAN_BODY_EFFECTS
                 ) -> None:
        self.renderer = renderer
        self.effects = effects
        self._shake = np.zeros((0, 3))

    def shake_rotation(self, frame_index: int) -> np.ndarray:
        """Frame ``frame_index``'s shake, a rotation in the camera frame, shape (3, 3)."""
        if self.effects.shake_deg <= 0.0:
            return np.eye(3)
        if frame_index >= len(self._shake):
            count = max(frame_index + 1, 2 * len(self._shake), 64)
            rng = np.random.default_rng([self.effects.seed, 7919])
            a = SHAKE_RETURN_PER_FRAME
            step = math.radians(self.effects.shake_deg) * math.sqrt(1.0 - a * a)
            kicks = rng.normal(0.0, step, size=(count, 3))
            walk = np.zeros((count, 3))
            for k in range(1, count):
                walk[k] = a * walk[k - 1] + kicks[k]
            self._shake = walk
        rotation, _ = cv2.Rodrigues(self._shake[frame_index])
        return np.asarray(rotation, dtype=float)

    def camera_pose(self, frame_index: int) -> CameraPose:
        """The (shaken) camera of frame ``frame_index``."""
        nominal = self.renderer.scene.camera_pose
        if self.effects.shake_deg <= 0.0:
            return nominal
        return CameraPose(self.shake_rotation(frame_index) @ nominal.rotation,
                          nominal.position_m)

    def gain(self, frame_index: int, time_s: float) -> float:
        """Frame ``frame_index``'s lighting gain (1 without flicker)."""
        effects = self.effects
        if effects.flicker_amplitude <= 0.0:
            return 1.0
        if effects.flicker_hz > 0.0:
            return 1.0 + effects.flicker_amplitude * math.sin(2.0 * math.pi
                                                              * effects.flicker_hz * time_s)
        rng = np.random.default_rng([effects.seed, frame_index, 31])
        return 1.0 + effects.flicker_amplitude * float(rng.uniform(-1.0, 1.0))

    def frame(self, pose_at: Callable[[float], BoxPose], frame_index: int, time_s: float,
              frame_interval_s: float) -> EffectsFrame:
        """Frame ``frame_index`` at ``time_s`` [s]: BGR uint8 with the effects applied."""
        camera = self.camera_pose(frame_index)
        override = None if camera is self.renderer.scene.camera_pose else camera
        times = exposure_times_s(time_s, frame_interval_s, self.effects)
        grey = np.zeros((self.renderer.scene.intrinsics.height_px,
                         self.renderer.scene.intrinsics.width_px))
        for t in times:
            grey += self.renderer.render_grey(pose_at(float(t)), camera_pose=override)
        grey /= len(times)
        gain = self.gain(frame_index, time_s)
        grey *= gain
        if self.effects.noise_std > 0.0:
            rng = np.random.default_rng([self.effects.seed, frame_index, 17])
            grey += rng.normal(0.0, self.effects.noise_std, size=grey.shape)
        image = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
        return EffectsFrame(cv2.cvtColor(image, cv2.COLOR_GRAY2BGR), camera, gain)
