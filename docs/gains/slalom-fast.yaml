# the cascade and geometric controllers on the slalom at 9 m/s along the legs (docs/baselines.md)
speed: 9.0
