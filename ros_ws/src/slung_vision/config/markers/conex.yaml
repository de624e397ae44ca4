# Default fiducial markers on the 1/11 CONEX (pose/layout.py format): one 0.1 m
# DICT_4X4_50 marker centred on each vertical face and on the bottom, ids 0-4.
# slung-render --camera-view ... --markers this file; the marker pose estimator reads it too.
dictionary: DICT_4X4_50
box_length_m: 0.22168
box_width_m: 0.16626
box_height_m: 0.16626
markers:
  - {id: 0, face: downstream, size_m: 0.1, offset_m: [0.0, 0.0]}
  - {id: 1, face: upstream, size_m: 0.1, offset_m: [0.0, 0.0]}
  - {id: 2, face: port, size_m: 0.1, offset_m: [0.0, 0.0]}
  - {id: 3, face: starboard, size_m: 0.1, offset_m: [0.0, 0.0]}
  - {id: 4, face: bottom, size_m: 0.1, offset_m: [0.0, 0.0]}
