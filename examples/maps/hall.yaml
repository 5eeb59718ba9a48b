# A 6 m x 6 m hall split by a wall: starts in the lower half must go round its end.
version: 1
name: hall
resolution: 0.05
boundary: {rect: [0.0, 0.0, 6.0, 6.0]}
obstacles:
  - {rect: {center: [2.0, 3.0], size: [4.0, 0.2], angle_deg: 0}}
goal: [1.2, 4.6]
robot: {radius: 0.15, mass: 1.8}
object: {rect: {size: [1.2, 0.8]}, mass: 0.1}
