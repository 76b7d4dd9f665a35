# The report's course mirrored: the first gate on the left (x = -5 m).
gates:
  - center: [-5.0, 15.0, 2.0]
  - center: [5.0, 30.0, 2.0]
  - center: [-5.0, 45.0, 2.0]
  - center: [5.0, 60.0, 2.0]
  - center: [-5.0, 75.0, 2.0]
