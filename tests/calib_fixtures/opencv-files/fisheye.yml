%YAML:1.0
---
image_width: 1280
image_height: 960
fisheye_model: 1
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 420., 0., 655., 0., 4.2150000000000000e+02, 482., 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 6.0999999999999999e-02, -1.4000000000000000e-02,
       5.1999999999999998e-03, -1.1000000000000001e-03 ]
