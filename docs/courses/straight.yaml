# Five gates on a straight line along world +y, 15 m apart.
gates:
  - center: [0.0, 15.0, 2.0]
  - center: [0.0, 30.0, 2.0]
  - center: [0.0, 45.0, 2.0]
  - center: [0.0, 60.0, 2.0]
  - center: [0.0, 75.0, 2.0]
