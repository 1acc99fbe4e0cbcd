%YAML:1.0
---
image_width: 1280
image_height: 800
fisheye_model: 1
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 420.5, 0., 641.20000000000005, 0., 420.10000000000002,
       399.80000000000001, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 4
   cols: 1
   dt: d
   data: [ 0.0123, -0.0044999999999999997, 0.00071000000000000002,
       -0.00012 ]
