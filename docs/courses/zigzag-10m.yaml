# A zig-zag with 10 m spacing.
gates:
  - center: [3.0, 10.0, 2.0]
  - center: [-3.0, 20.0, 2.0]
  - center: [3.0, 30.0, 2.0]
  - center: [-3.0, 40.0, 2.0]
  - center: [3.0, 50.0, 2.0]
