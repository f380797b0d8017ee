# The lab with the P3DX's stock SICK LMS200 (180°), perfect encoders and nobody walking about.
name: lab (LMS200, ideal encoders)
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
lidar: sick_lms200
encoder_noise: ideal
people: false
