"""Rendered tunnel video with exact ground truth.

- :mod:`.planar`: the 2-D looks, the box's cross section swinging in the plane normal
  to the camera axis (``slung-render`` without a camera file);
- :mod:`.scene`: what those looks draw and where (SceneGeometry, RenderEffects);
- :mod:`.trace`: the swing trace (or pose trace) that drives a render.
"""
