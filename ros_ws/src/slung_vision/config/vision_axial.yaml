# vision node: a camera looking upstream along the tunnel axis sees the swing angle.
# detector: auto (the default) says in the log and in /diagnostics what it chose and why.
# The pivot is calibrated from the arc of the first 300 frames; give pivot_u_px and
# pivot_v_px instead (and calibrate_pivot: false) when it is known.
/**:
  ros__parameters:
    video_path: ''
    detector: auto          # finds the swinging load and picks its detector
    calibrate_pivot: true
    calibration_frames: 300
    camera_view: axial
    angle_sign: 1
    opening_px: 5
    edge_margin_px: 3
    min_area_px: 30.0
    area_tolerance: 0.25
    radius_tolerance: 0.1
    min_confidence: 0.3
    start_time_s: 0.0
    realtime: true
    publish_image: false
    camera_frame_id: camera_optical
    tunnel_frame_id: tunnel
    centre_distance_m: 0.472382
