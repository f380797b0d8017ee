image: lab.pgm
mode: trinary
resolution: 0.050
origin: [-0.350, -0.350, 0.0]
negate: 0
occupied_thresh: 0.650
free_thresh: 0.196
