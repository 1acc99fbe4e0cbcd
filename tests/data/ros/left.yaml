image_width: 1920
image_height: 1080
camera_name: narrow_stereo/left
camera_matrix:
  rows: 3
  cols: 3
  data: [1059.2173,    0.    ,  968.3315,
            0.    , 1058.9642,  541.7208,
            0.    ,    0.    ,    1.    ]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.043123, 0.012751, 0.000213, -0.000341, -0.006212]
rectification_matrix:
  rows: 3
  cols: 3
  data: [ 0.99999766, -0.00188171, -0.00107002,
          0.00188058,  0.99999768, -0.00105284,
          0.00107199,  0.00105083,  0.99999887]
projection_matrix:
  rows: 3
  cols: 4
  data: [1056.17838,    0.     ,  959.68023,    0.     ,
            0.     , 1056.17838,  540.14134,    0.     ,
            0.     ,    0.     ,    1.     ,    0.     ]
