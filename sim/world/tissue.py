"""Where the tissue seen in a frame lies in the rest anatomy: the world's breathing and probe pressure.

``rest_map(world, vol, breath, t_s, patient_T_P, force_n)`` is the callable ``p_seen [..., 3] ->
p_rest [..., 3]`` (patient mm) that the imaging applies to every sample and pixel. The probe
presses the tissue where it is now, so its compression is undone first, then the breathing.
With neither source on it is the ideal world's rigid offset, the same operations as before.
"""

from __future__ import annotations

from sim import breathing as br
from sim.anatomy.base import Anatomy
from sim.imaging import ultrasound as us
from sim.world import breathing_field, pressure
from sim.world.config import WorldConfig


def breathing_rest_map(world: WorldConfig, vol: Anatomy, breath: br.BreathingParams, t_s):
    """``p_seen [..., 3] -> p_rest [..., 3]`` (patient mm) of the breathing alone at ``t_s`` (s): the
    non-rigid field with the world's ``breathing`` source, else the rigid offset."""
    if world.on("breathing"):
        return lambda p: breathing_field.rest_points(vol, breath, world.breathing, p, t_s)
    return us.rigid_rest(breath, t_s)


def rest_map(world: WorldConfig, vol: Anatomy, breath: br.BreathingParams, t_s, patient_T_P, force_n):
    """``p_seen [..., 3] -> p_rest [..., 3]`` at time ``t_s`` (s) with the probe at ``patient_T_P``
    ``[4, 4]`` (mm) pressing with ``force_n`` (N)."""
    unbreathe = breathing_rest_map(world, vol, breath, t_s)
    if not world.on("pressure"):
        return unbreathe
    return lambda p: unbreathe(pressure.uncompressed_points(world.pressure, p, patient_T_P, force_n))
