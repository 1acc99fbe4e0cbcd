%YAML:1.0
---
calibration_time: "Tue 14 May 2024 10:21:07 CEST"
nr_of_frames: 3
image_width: 1920
image_height: 1080
board_width: 9
board_height: 6
square_size: 25.
marker_size: 15.
# flags: +fix_principal_point +zero_tangent_dist
flags: 12
fisheye_model: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 1059.2173, 0., 968.33150000000001, 0., 1058.9641999999999,
       541.72080000000005, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -0.043122800000000003, 0.012751200000000001, 0.000213,
       -0.00034099999999999999, -0.0062116999999999997 ]
avg_reprojection_error: 0.21429999999999999
per_view_reprojection_errors: !!opencv-matrix
   rows: 3
   cols: 1
   dt: f
   data: [ 0.209999993, 0.189999998, 0.230000004 ]
# a set of 6-tuples (rotation vector + translation vector) for each view
extrinsic_parameters: !!opencv-matrix
   rows: 3
   cols: 6
   dt: d
   data: [ 0.0012301533574825742, 0.29874553750846988,
       -0.27413785536221758, -0.89059183875727421, -0.45467078517172255,
       -0.99164655499646237, 0.060143602597438485, 1.3402152455545335,
       -0.49220651855132963, -0.62047489981994042, 0.48984205018519822,
       0.35688700816006075, 0.10541424899789856, -0.93046804470820466,
       -0.029251822463273489, 0.69530319445828781, -1.3442145472850819,
       -0.45761576104021817 ]
image_points: !!opencv-matrix
   rows: 3
   cols: 4
   dt: "2f"
   data: [ 622.179199, 988.960144, 215.308701, 160.212036, 612.539612,
       43.942009, 35.6802788, 514.888794, 466.206024, 917.167786,
       629.226257, 514.117676, 496.873444, 247.514923, 11.7940254,
       192.402145, 692.032104, 200.60672, 369.536316, 3.73424196,
       830.047729, 154.461075, 267.599304, 880.332153 ]
