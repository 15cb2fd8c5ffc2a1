"""Gain profiles (config/impedance_profiles.yaml): named sets of per-limb factors on the nominal gains.

A profile gives, for every limb, a stiffness factor and a damping factor applied to the limb's gains of
config/impedance.yaml (the nominal gains, which the node keeps from its start). The file names no joint: the
joints and their nominal gains stay in one place.
"""
from __future__ import annotations

import math
from pathlib import Path

import yaml

from coman_description.robot import LIMBS

NOMINAL = "nominal"


def profiles_path() -> Path:
    """config/impedance_profiles.yaml of the source tree (development install), else the copy in share/."""
    source = Path(__file__).resolve().parents[3] / "config" / "impedance_profiles.yaml"
    if source.is_file():
        return source
    from ament_index_python.packages import get_package_share_directory  # installed (colcon/pip) layouts

    return Path(get_package_share_directory("coman_impedance")) / "config" / "impedance_profiles.yaml"


def load_profiles(path: str | Path | None = None) -> dict[str, dict[str, tuple[float, float]]]:
    """{profile: {limb: (stiffness factor, damping factor)}}; ValueError names what is wrong in the file."""
    path = Path(path) if path else profiles_path()
    document = yaml.safe_load(path.read_text())
    profiles = document.get("profiles") if isinstance(document, dict) else None
    if not isinstance(profiles, dict) or NOMINAL not in profiles:
        raise ValueError(f"{path}: needs a mapping 'profiles' with at least '{NOMINAL}'")
    out = {}
    for name, limbs in profiles.items():
        if not isinstance(limbs, dict) or set(limbs) != set(LIMBS):
            raise ValueError(f"{path}: profile {name!r} must give exactly the limbs {', '.join(LIMBS)}")
        out[name] = {}
        for limb, factors in limbs.items():
            try:
                pair = (float(factors["stiffness"]), float(factors["damping"]))
            except (KeyError, TypeError, ValueError):
                raise ValueError(f"{path}: {name}.{limb} needs numbers 'stiffness' and 'damping'") from None
            if not all(math.isfinite(f) and f >= 0.0 for f in pair):
                raise ValueError(f"{path}: {name}.{limb} factors must be finite and >= 0 (got {pair})")
            out[name][limb] = pair
    return out
