"""The camera: its model (intrinsics, distortion, pose in the tunnel), its calibration,
and the pivot pixel fitted from the arc the load sweeps (:mod:`.pivot`)."""
