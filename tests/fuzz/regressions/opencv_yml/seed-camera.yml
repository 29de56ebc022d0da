%YAML:1.0
---
image_width: 640
image_height: 480
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 584., 0., 3.1950000000000000e+02, 0., 584.,
       2.3950000000000000e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -3.2000000000000001e-01, 1.4000000000000001e-01, 0., 0., 0. ]
R: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ -6.6062789489202467e-01, 7.5071351692275523e-01, 0.,
       3.2510817678900988e-01, 2.8609519557432872e-01,
       -9.0136242014753010e-01, -6.7666495245095848e-01,
       -5.9546515815684353e-01, -4.3306556956861342e-01 ]
T: !!opencv-matrix
   rows: 3
   cols: 1
   dt: d
   data: [ 0., 8.1122617813277720e-01, 4.0843496529939856e+00 ]
