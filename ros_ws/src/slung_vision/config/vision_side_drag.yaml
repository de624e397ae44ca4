# vision node: a side camera (downstream to the image right) sees the trailing angle,
# and the node publishes DragEstimate, C_D = m g tan(phi) / (q S_ref), over a 2 s window.
# The load is the 1/11-scale CONEX (4352 lb / 11^3) at 15 mph; S_ref is its frontal
# area, width x height (6 ft x 6 ft / 11^2).
/**:
  ros__parameters:
    video_path: ''
    detector: threshold
    threshold_method: otsu
    threshold_polarity: dark
    calibrate_pivot: false
    pivot_u_px: 319.5
    pivot_v_px: 38.4
    camera_view: side
    angle_sign: 1
    radius_tolerance: 0.1
    mass_kg: 1.483109
    air_density_kg_m3: 1.225
    freestream_speed_m_s: 6.7056
    reference_area_m2: 0.027642
    gravity_m_s2: 9.80665
    drag_window_s: 2.0
    realtime: true
