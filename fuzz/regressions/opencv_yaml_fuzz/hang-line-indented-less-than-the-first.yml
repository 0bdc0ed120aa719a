%YAML:1.0ncv-matrix
   rows: 3
  : s-o-lc-
image%%%/%%%cols:-%%%th:“e_0 ]
