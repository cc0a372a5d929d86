"""Named parametric volunteers: anatomy and breathing configs plus the seed that draws them
(``configs/volunteer/*.yaml``; v1, v2 and random ones)."""

from __future__ import annotations

import dataclasses
import pathlib

import jax

from sim import breathing as breathing_lib
from sim.anatomy.phantom import Volunteer
from sim.anatomy.phantom_sample import VolunteerConfig, sample_volunteer


@dataclasses.dataclass(frozen=True)
class Preset:
    """A named volunteer: anatomy and breathing configs plus the seed that draws them."""

    name: str
    seed: int
    anatomy: VolunteerConfig
    breathing: breathing_lib.BreathingConfig

    def keys(self) -> tuple[jax.Array, jax.Array]:
        root = jax.random.PRNGKey(self.seed)
        return jax.random.fold_in(root, 0), jax.random.fold_in(root, 1)

    def build(self) -> tuple[Volunteer, breathing_lib.BreathingParams]:
        """``(Volunteer, BreathingParams)`` drawn from the seed."""
        ka, kb = self.keys()
        return sample_volunteer(ka, self.anatomy), breathing_lib.sample_breathing(kb, self.breathing)

    @classmethod
    def from_dict(cls, d: dict) -> "Preset":
        """From the plain keys of ``configs/volunteer/*.yaml``: name, seed, anatomy, breathing."""
        return cls(
            name=str(d.get("name", "custom")), seed=int(d.get("seed", 0)),
            anatomy=VolunteerConfig.from_dict(dict(d.get("anatomy") or {})),
            breathing=breathing_lib.BreathingConfig.from_dict(dict(d.get("breathing") or {})),
        )


def load_preset(path: str | pathlib.Path) -> Preset:
    """Read a ``configs/volunteer/*.yaml`` file (plain keys) into a :class:`Preset`."""
    import yaml

    with open(path) as f:
        return Preset.from_dict(yaml.safe_load(f))


V1_ANATOMY = dict(
    aorta_length_mm=150.0, aorta_radius_mm=10.0, aorta_taper=0.85, aorta_x_mm=8.0, sway_mm=3.0,
    wall_mm=2.0, aneurysm_prob=1.0, aneurysm_max_diameter_mm=50.0, aneurysm_length_mm=70.0,
    aneurysm_centre_frac=0.35, spine_depth_mm=82.0, fat_mm=14.0, muscle_mm=10.0, gas_prob=0.5,
)
V1_BREATHING = dict(period_s=4.0, amplitude_mm=8.0, n_exp=2.0, ap_fraction=0.6, cc_per_ap=0.8)
V2_ANATOMY = dict(
    aorta_length_mm=140.0, aorta_radius_mm=9.0, aorta_taper=0.8, aorta_x_mm=5.0, sway_mm=5.0,
    wall_mm=1.8, aneurysm_prob=1.0, aneurysm_max_diameter_mm=40.0, aneurysm_length_mm=55.0,
    aneurysm_centre_frac=0.3, spine_depth_mm=76.0, fat_mm=22.0, muscle_mm=8.0, gas_prob=0.7,
    belly_curv_x=0.0018, lordosis_mm=6.0,
)
V2_BREATHING = dict(period_s=3.5, amplitude_mm=11.0, n_exp=1.5, ap_fraction=0.45, cc_per_ap=0.6,
                    period_cv=0.15, amplitude_cv=0.2)


def v1() -> Preset:
    """Slim volunteer, 50 mm infrarenal AAA, calm breathing (4 s, 8 mm)."""
    return Preset.from_dict(dict(name="v1", seed=1, anatomy=V1_ANATOMY, breathing=V1_BREATHING))


def v2() -> Preset:
    """Heavier volunteer (thicker fat, shallower spine), 40 mm AAA, faster deeper breathing."""
    return Preset.from_dict(dict(name="v2", seed=2, anatomy=V2_ANATOMY, breathing=V2_BREATHING))


def random_preset(seed: int) -> Preset:
    """A volunteer drawn from the default ranges with ``seed``."""
    return Preset(name=f"random-{seed}", seed=int(seed), anatomy=VolunteerConfig(),
                  breathing=breathing_lib.BreathingConfig())
