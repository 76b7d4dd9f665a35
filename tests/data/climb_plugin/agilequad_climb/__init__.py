"""An agilequad task plugin: climb from 1 m to a target altitude and hold it."""
