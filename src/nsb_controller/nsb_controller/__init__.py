"""ROS-free core of the NSB formation supervisor (numpy only).

Modules: paths (path interface and path frame), tasks (COLAV, formation, path
tasks), obstacle_avoidance (collision cones), nsb (config + supervisor),
sim_ideal (double-integrator fleet for tests).
"""
from .nsb import MissionConfig, NsbGains, NsbOutput, NsbSupervisor
from .paths import (EllipsePath, HelixPath, Path, PathFrame, SpiralPath, StraightLinePath,
                    closest_xi, path_frame, path_from_config)

__all__ = [
    "MissionConfig", "NsbGains", "NsbOutput", "NsbSupervisor",
    "Path", "PathFrame", "SpiralPath", "StraightLinePath", "EllipsePath", "HelixPath",
    "path_frame", "path_from_config", "closest_xi",
]
