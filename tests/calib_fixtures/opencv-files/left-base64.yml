%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: !!binary |
      MWQgICAgICAgICAgICAgICAgICAgICAgFK5H4XqmgEAAAAAAAAAAAAAAAAAAaHVA
      AAAAAAAAAAA9CtejcKeAQBSuR+F6PG1AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAPA/
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: !!binary |
      MWQgICAgICAgICAgICAgICAgICAgICAgge1gxD4B0r9QxY1bzM+dP2NZtCns3FM/
      Z472iU11Ir86lKEqptLDPw==
avg_reprojection_error: 1.9633463803400000e-01
