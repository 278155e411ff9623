<?xml version="1.0"?>
<opencv_storage>
<image_width>640</image_width>
<image_height>480</image_height>
<camera_matrix type_id="opencv-matrix">
  <rows>3</rows>
  <cols>3</cols>
  <dt>d</dt>
  <data>
    5.3280999999999995e+02 0. 3.4250000000000000e+02 0.
    5.3292999999999995e+02 2.3388999999999999e+02 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix">
  <rows>1</rows>
  <cols>5</cols>
  <dt>d</dt>
  <data>
    -2.8132600000000002e-01 2.9113000000000000e-02
    1.2123399999999999e-03 -1.4082499999999999e-04
    1.5486600000000000e-01</data></distortion_coefficients>
<avg_reprojection_error>1.9633463803400000e-01</avg_reprojection_error>
</opencv_storage>
