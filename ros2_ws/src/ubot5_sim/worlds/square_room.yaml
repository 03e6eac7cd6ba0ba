# A 5 m x 5 m room with one interior wall; walls as [x0, y0, x1, y1] in metres (world frame).
walls:
  - [-2.5, -2.5, 2.5, -2.5]
  - [2.5, -2.5, 2.5, 2.5]
  - [2.5, 2.5, -2.5, 2.5]
  - [-2.5, 2.5, -2.5, -2.5]
  - [0.0, -2.5, 0.0, 1.0]
