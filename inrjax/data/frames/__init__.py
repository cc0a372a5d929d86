"""Tracked frames from a folder (``data=frames``): images, poses, optional masks and timestamps, and a
probe YAML stating the geometry and the poses' convention."""

from inrjax.data.frames.folder import read_frame_folder, read_masks, read_poses, read_stack
from inrjax.data.frames.probe_file import ProbeFile, read_probe_file

__all__ = ["ProbeFile", "read_frame_folder", "read_masks", "read_poses", "read_probe_file", "read_stack"]
