image_width: 1920
image_height: 1080
camera_name: narrow_stereo/right
camera_matrix:
  rows: 3
  cols: 3
  data: [1061.0427,    0.    ,  955.1804,
            0.    , 1060.5519,  538.2946,
            0.    ,    0.    ,    1.    ]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.041881, 0.011963, -0.000127, 0.000219, -0.005835]
rectification_matrix:
  rows: 3
  cols: 3
  data: [ 0.99999409, -0.00118398,  0.00322676,
          0.00118058,  0.99999875,  0.00105374,
         -0.003228  , -0.00104993,  0.99999424]
projection_matrix:
  rows: 3
  cols: 4
  data: [1056.17838,    0.     ,  959.68023, -126.67245,
            0.     , 1056.17838,  540.14134,    0.     ,
            0.     ,    0.     ,    1.     ,    0.     ]
