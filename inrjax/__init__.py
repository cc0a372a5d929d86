"""inrjax: breathing-compensated 3D ultrasound reconstruction with implicit neural representations."""

from inrjax.types import Cohort, Mesh, ProbeGeometry, Sweep, SweepError

__all__ = ["Cohort", "Mesh", "ProbeGeometry", "Sweep", "SweepError"]
__version__ = "0.1.0"
