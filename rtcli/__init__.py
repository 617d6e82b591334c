"""rtcli: teach-and-replay and adaptive control of a rotation-translation robot, in simulation."""

__version__ = "0.1.0"
