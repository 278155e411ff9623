image_width: 1280
image_height: 960
camera_name: fisheye
camera_matrix:
  rows: 3
  cols: 3
  data: [420.0, 0.0, 655.0, 0.0, 421.5, 482.0, 0.0, 0.0, 1.0]
distortion_model: equidistant
distortion_coefficients:
  rows: 1
  cols: 4
  data: [0.061, -0.014, 0.0052, -0.0011]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1, 0, 0, 0, 1, 0, 0, 0, 1]
projection_matrix:
  rows: 3
  cols: 4
  data: [420.0, 0.0, 655.0, 0.0, 0.0, 421.5, 482.0, 0.0, 0.0, 0.0, 1.0, 0.0]
