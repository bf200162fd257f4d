# A FLIR-like radiometric LWIR camera (e.g. a 640 x 480 microbolometer with a 25 deg lens):
# square pixels, f = 320 / tan(12.5 deg) = 1443.4 px, so 25.0 deg x 18.9 deg field of view;
# principal point at the image centre, no distortion. ROS camera_calibration format.
image_width: 640
image_height: 480
camera_name: flir_640x480
camera_matrix:
  rows: 3
  cols: 3
  data: [1443.40, 0.0, 319.5, 0.0, 1443.40, 239.5, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [0.0, 0.0, 0.0, 0.0, 0.0]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [1443.40, 0.0, 319.5, 0.0, 0.0, 1443.40, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0]
