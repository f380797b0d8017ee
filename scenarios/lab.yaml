# The default lab: the P3DX with a 360° lidar, low wheel slip, three people walking.
name: lab
world: ../maps/lab_world.yaml
map: ../maps/lab.yaml
robot: ../urdf/p3dx.urdf
lidar: rplidar_a2
encoder_noise: low
people: true
seed: 0
start: [1.45, 1.0, 90]
localization: ground_truth
