# The warehouse of the paper (Table 2, Fig. 5): 6.0 m x 7.5 m, goal between the two shelves.
version: 1
name: warehouse
resolution: 0.05
boundary: {rect: [-0.5, -3.75, 5.5, 3.75]}
obstacles:
  - {rect: {center: [4.25, 1.65], size: [1.13, 0.54], angle_deg: 0}}
  - {rect: {center: [4.6, -1.55], size: [1.00, 0.56], angle_deg: 0}}
  - {circle: {center: [0.7, -0.05], radius: 0.38}}
goal: [5.0, 0.0]
robot: {radius: 0.15, mass: 1.8}
object: {rect: {size: [1.2, 0.8]}, mass: 0.1}
