# A 90-degree turn to the left: two gates along +y, one rotated, two along -x.
gates:
  - center: [0.0, 12.0, 2.0]
  - center: [0.0, 24.0, 2.5]
  - center: [-6.0, 33.0, 2.5]
    yaw_deg: 45.0
  - center: [-16.0, 36.0, 2.0]
    yaw_deg: 90.0
  - center: [-28.0, 36.0, 2.0]
    yaw_deg: 90.0
    size: [2.5, 2.0]
start: [0.0, 0.0, 2.0]
