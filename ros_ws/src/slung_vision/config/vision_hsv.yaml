# vision node: an orange load against a cluttered, grey view, found by its colour.
# OpenCV hue runs 0..179; orange is about 5..25.
/**:
  ros__parameters:
    video_path: ''
    detector: hsv
    hsv_lower: [5, 120, 80]
    hsv_upper: [25, 255, 255]
    calibrate_pivot: true
    camera_view: axial
    opening_px: 5
    min_confidence: 0.3
    realtime: true
