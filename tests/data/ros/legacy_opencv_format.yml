%YAML:1.0
---
save_time: "Thu Jan  9 14:02:11 2014\n"
image_width: 1920
image_height: 1080
camera_name: camera
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1059.2173, 0., 968.33150000000001, 0., 1058.9641999999999,
       541.72080000000005, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 1
   cols: 5
   dt: d
   data: [ -0.043122800000000003, 0.012751200000000001, 0.000213,
       -0.00034099999999999999, -0.0062116999999999997 ]
rectification_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]
projection_matrix: !!opencv-matrix
   rows: 3
   cols: 4
   dt: d
   data: [ 1059.2173, 0., 968.33150000000001, 0., 0., 1058.9641999999999,
       541.72080000000005, 0., 0., 0., 1., 0. ]
