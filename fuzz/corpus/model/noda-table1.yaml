# The paper's table 1 exactly (Noda, "A multiple-regression model of hand-tip motion for
# building a 3-D interface - extension to 3-D motion"): partial regression coefficients.
# Transcribed from the paper's table 1 (also kept as tests/data/table1_coefficients.csv);
# model/model_test.cpp checks every value against it.
#   x_i = a[i][1] x1 + a[i][2] y1 + a[i][3] z1 + a[i][4] txy1 + a[i][5] txz1 + a[i][6] tyz1
#       + a[i][7] x9 + a[i][8] y9 + a[i][9] z9 + a[i][10] txy9 + a[i][11] txz9 + a[i][12] tyz9 + a[i][13]
#   (y_i with b, z_i with c; joints i = 2, 3, 4, 5, 7, 8; positions in mm, angles in degrees)
# The paper does not state units or how the angles are measured; mm, degrees and the atan2 reading
# of figure 4 are this project's interpretation (docs: model/features.h).
format: yubi.model/1
description: Noda, table 1 (seed paper), world frame
frame: world
angle_convention: atan2
inputs: [x1, y1, z1, txy1, txz1, tyz1, x9, y9, z9, txy9, txz9, tyz9]
coefficients:
  a:  # x coordinate
    2: [0.63, -0.07, 0.27, -0.16, 0.16, 0, -0.05, 0.05, 0.04, 0.01, -0.20, -0.01, -8.24]
    3: [0.39, -0.12, 0.38, -0.22, 0.30, 0, -0.09, 0.09, 0.07, 0.02, -0.29, -0.01, -22.34]
    4: [0.11, -0.06, 0.06, -0.07, 0.07, 0.01, -0.07, 0.17, 0.09, 0.03, -0.27, 0, 31.28]
    5: [-0.01, 0.01, -0.01, 0.01, -0.01, 0, 0.11, 0.15, 0.08, 0.04, 0.04, 0, -17.39]
    7: [0.01, 0, -0.03, 0, -0.02, 0, 0.33, 0.33, 0.12, 0.08, 0.03, 0, -26.03]
    8: [0.01, 0, -0.02, 0.01, -0.01, 0, 0.77, 0.08, 0.13, 0.02, 0.16, 0, -27.20]
  b:  # y coordinate
    2: [0.01, 0.68, -0.04, -0.02, 0.02, 0, -0.05, -0.01, -0.01, -0.01, -0.03, 0, 14.81]
    3: [0.02, 0.41, -0.07, 0.01, 0.01, 0, -0.07, -0.02, -0.01, -0.02, -0.05, 0, 26.01]
    4: [0.01, 0.05, -0.03, 0.01, -0.02, 0, -0.05, 0.05, -0.01, 0.02, -0.05, 0, 22.78]
    5: [-0.01, 0.02, 0, 0.01, -0.01, 0, 0.04, 0.09, -0.01, 0.04, 0.03, 0, -2.76]
    7: [-0.02, 0.04, -0.01, 0.03, -0.03, 0, 0.15, 0.40, -0.06, 0.14, 0.07, 0, -12.76]
    8: [0, 0.01, -0.01, 0.01, -0.01, 0, -0.06, 0.89, -0.08, 0.15, -0.16, 0, 1.53]
  c:  # z coordinate
    2: [0.06, -0.12, 0.86, -0.13, 0.31, 0, 0, -0.01, 0.01, -0.01, 0, 0, -10.19]
    3: [0.08, -0.18, 0.62, -0.10, 0.36, 0.01, 0, -0.03, 0.03, -0.02, 0.02, 0, -0.40]
    4: [0.03, -0.16, 0.19, -0.03, 0.10, 0, 0.02, 0.01, 0.06, -0.01, 0.02, 0, 53.64]
    5: [0.01, -0.03, 0.02, -0.02, 0.02, 0, 0.01, -0.04, 0.19, -0.03, 0.04, 0, 9.79]
    7: [0.02, -0.04, 0.03, -0.02, 0.03, 0, 0.23, -0.13, 0.45, -0.04, 0.25, 0, -2.88]
    8: [0, 0, 0.01, 0, 0.01, 0, 0.25, -0.12, 0.75, -0.04, 0.24, 0, -7.76]
