"""Perception: egocentric RGB-D views to relevancy maps, fused 3D relevancy, and detections.

Pure numpy (torch only inside the `clip` backend). Never imports tasks, ManiSkill or SAPIEN:
views arrive as `View` records and receptacles as `memory.boxes.Box`es (of memory, perception
imports only that box).
"""
from perception.camera import View, backproject, project
from perception.fusion import PointCloud, VoxelGrid, fuse_views, lift, open_minus_closed
from perception.localize import Detection, localize
from perception.query import Query, QueryError, parse_query
from perception.relevancy import available, get_backend, register

__all__ = [
    "View", "backproject", "project",
    "PointCloud", "VoxelGrid", "fuse_views", "lift", "open_minus_closed",
    "Detection", "localize",
    "Query", "QueryError", "parse_query",
    "available", "get_backend", "register",
]
