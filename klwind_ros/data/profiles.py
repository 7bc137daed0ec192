"""World profiles: what belongs to a world's demonstrations, and the profile a model carries.

A :class:`WorldProfile` (``config/profiles.yaml``) says, for the kinematic and the physics
world, which demonstration set is theirs, which physics file, which planner settings, how many
latent states, how long a closed-loop case runs, how the main job's robustness rows and
baselines run. The trainer writes the profile of the world its bags were made in into the
model file's header (:func:`profile_for_bags`, :meth:`WorldProfile.header`) with the physics
those bags were made in, and everything that runs a model reads it back from there
(:class:`ModelProfile`, :func:`model_profile`): a physics model then runs in its physics world
with its planner settings wherever it is given, and an explicit setting still wins.
"""
from __future__ import annotations

import dataclasses
import enum
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..core.band.physics import PhysicsSettings, Resolution, load_physics, physics_from_dict
from ..core.band.world import WorldKind
from ..core.yaml_map import read_mapping, section
from .config import load_node_params
from ..files import config_path

REPO = Path(__file__).resolve().parents[2]
#: the profile of bags no manifest lists (a real robot's recordings) and of model files
#: written before profiles
DEFAULT_PROFILE = WorldKind.KINEMATIC.value
#: a model file's header key
HEADER_KEY = 'profile'


class CaseStart(str, enum.Enum):
    """Where the main job's closed-loop cases start the right arm."""

    FIRST = 'first'                  # the first demonstration's first pose, every case
    NEAREST_HAND = 'nearest_hand'    # the first pose of the demonstration that starts at the
    #                                  hand distance nearest the case's H_ref


@dataclass(frozen=True)
class WorldProfile:
    """One world's entry of ``config/profiles.yaml`` (the file says what each field is)."""

    name: str
    world: str
    demonstrations: str
    heldout_demonstrations: str | None
    physics_file: str | None
    band_resolution: str | None
    planner_file: str | None
    states: int
    case_s: float
    two_winding_case_s: float
    robustness_windings: int | None
    baselines: str
    case_start: str

    def __post_init__(self) -> None:
        WorldKind.parse(self.world)
        if not isinstance(self.states, int) or isinstance(self.states, bool) \
                or self.states < 2:
            raise ValueError(f'states: an integer >= 2, got {self.states!r}')
        for name in ('case_s', 'two_winding_case_s'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not np.isfinite(value) or value <= 0:
                raise ValueError(f'{name}: seconds > 0, got {value!r}')
        if self.robustness_windings not in (None, 1, 2):
            raise ValueError(f'robustness_windings: 1, 2 or null, got '
                             f'{self.robustness_windings!r}')
        if (self.world == WorldKind.PHYSICS.value) != (self.physics_file is not None):
            raise ValueError('physics_file: a physics world needs one, a kinematic world none')
        if self.case_start not in {c.value for c in CaseStart}:
            raise ValueError(f'case_start: one of {[c.value for c in CaseStart]}, got '
                             f'{self.case_start!r}')
        if self.band_resolution is not None:
            if self.physics_file is None:
                raise ValueError('band_resolution: only a physics world has a band to resolve')
            Resolution.parse(self.band_resolution)

    def demo_bags(self, root: Path = REPO) -> list[Path]:
        """The demonstration bags of this world's shipped set."""
        return sorted((root / self.demonstrations).glob('demo_*'))

    def heldout_bags(self, root: Path = REPO) -> list[Path]:
        """The demonstration bags of this world's held-out set (none if it has none)."""
        if self.heldout_demonstrations is None:
            return []
        return sorted((root / self.heldout_demonstrations).glob('demo_*'))

    def planner_settings(self) -> dict:
        """The planner settings that differ from the defaults (its ``planner_file``); ValueError
        naming the file for a name that is not a planner setting."""
        if self.planner_file is None:
            return {}
        from ..core.control.config import names
        path = config_path(self.planner_file)
        settings = load_node_params(path)
        unknown = sorted(set(settings) - set(names()))
        if unknown:
            raise ValueError(f'{path}: not planner settings: {unknown}')
        return settings

    def physics(self) -> PhysicsSettings | None:
        """The physics of this world (``scene.yaml``'s with the physics file's on top, at
        the profile's band resolution), or None for the kinematic world."""
        if self.physics_file is None:
            return None
        physics = load_physics(config_path('scene.yaml'), config_path(self.physics_file))
        if self.band_resolution is not None:
            physics = Resolution.parse(self.band_resolution).apply(physics)
        return physics

    def case_seconds(self, windings: int) -> float:
        """How long a closed-loop case that asks for ``windings`` runs, s."""
        return self.two_winding_case_s if windings == 2 else self.case_s

    def header(self, physics: dict | None = None, source: str = '') -> dict:
        """What the trainer writes into a model's header: this profile, with ``physics`` (the
        settings the bags were made in; default this profile's own) and the planner
        settings resolved, so that the file says by itself what it belongs to."""
        if physics is None and self.physics_file is not None:
            physics = dataclasses.asdict(self.physics())
        return {'name': self.name, 'world': self.world, 'physics': physics,
                'physics_file': self.physics_file, 'planner': self.planner_settings(),
                'case_s': float(self.case_s),
                'two_winding_case_s': float(self.two_winding_case_s), 'from': source}


@lru_cache(maxsize=4)
def _profiles(path: str) -> dict[str, WorldProfile]:
    data = section(read_mapping(Path(path), 'world profiles'), 'profiles', Path(path))
    fields = {f.name for f in dataclasses.fields(WorldProfile)} - {'name'}
    out = {}
    for name, entry in data.items():
        if not isinstance(entry, dict):
            raise ValueError(f'{path}: profile {name}: a mapping, got {type(entry).__name__}')
        missing, unknown = sorted(fields - set(entry)), sorted(set(entry) - fields)
        if missing or unknown:
            raise ValueError(f'{path}: profile {name}: ' + '; '.join(
                ([f'missing {missing}'] if missing else [])
                + ([f'unknown {unknown}'] if unknown else [])))
        try:
            out[str(name)] = WorldProfile(name=str(name), **entry)
        except (TypeError, ValueError) as exc:
            raise ValueError(f'{path}: profile {name}: {exc}') from None
    for kind in WorldKind:
        if kind.value not in out:
            raise ValueError(f'{path}: no profile for the {kind.value} world')
    return out


def load_profiles(path: str | Path | None = None) -> dict[str, WorldProfile]:
    """The world profiles of ``config/profiles.yaml`` by name; ValueError naming the file."""
    return dict(_profiles(str(path or config_path('profiles.yaml'))))


def world_profile(name: str) -> WorldProfile:
    """The profile named ``name`` (a world's name: ``kinematic``, ``physics``)."""
    profiles = load_profiles()
    if name not in profiles:
        raise ValueError(f'no world profile {name!r} (config/profiles.yaml has '
                         f'{sorted(profiles)})')
    return profiles[name]


def profile_for_bags(bags) -> tuple[WorldProfile, dict | None, str]:
    """The profile of the world ``bags`` were made in, the physics they were made in (their
    manifest's, None in the kinematic world) and where that was read; the default profile for
    bags no manifest lists. ValueError for bags of two worlds or scenes (as training)."""
    from .training_data import bag_origin, check_one_origin
    check_one_origin(bags)
    for bag in bags:
        origin = bag_origin(bag)
        if origin is None:
            continue
        profile = world_profile(origin['world'])
        physics = None
        if profile.world == WorldKind.PHYSICS.value:
            manifest = json.loads(Path(origin['manifest']).read_text())
            physics = manifest.get('physics')
            if physics is not None:     # checked now: a model must not carry what cannot run
                physics = dataclasses.asdict(physics_from_dict(physics, origin['manifest']))
        return profile, physics, origin['manifest']
    return world_profile(DEFAULT_PROFILE), None, 'none: the bags have no demos.json'


@dataclass(frozen=True)
class ModelProfile:
    """The world profile a model file carries: the world it was trained in, that world's
    physics (None in the kinematic world), the planner settings that differ from the
    defaults, the case lengths; ``note``: set where the file has none (written before
    profiles) and the default was taken."""

    name: str
    world: str
    physics: PhysicsSettings | None
    planner: dict
    case_s: float
    two_winding_case_s: float
    note: str | None = None

    def case_seconds(self, windings: int) -> float:
        return self.two_winding_case_s if windings == 2 else self.case_s


def model_profile(header: dict, source='the model') -> ModelProfile:
    """The profile in a model file's ``header``, checked; ValueError naming ``source``. A
    header without one (a file written before profiles) gives the default profile, with a
    note saying so."""
    entry = header.get(HEADER_KEY)
    if entry is None:
        profile = world_profile(DEFAULT_PROFILE)
        return ModelProfile(profile.name, profile.world, profile.physics(),
                            profile.planner_settings(), profile.case_s,
                            profile.two_winding_case_s,
                            note=f'{source}: no world profile in the file (written before '
                            f'profiles): the {profile.name} one')
    where = f'{source}: header {HEADER_KEY}'
    if not isinstance(entry, dict):
        raise ValueError(f'{where}: a mapping, got {type(entry).__name__}')
    try:
        world = WorldKind.parse(str(entry.get('world'))).value
    except ValueError as exc:
        raise ValueError(f'{where}: {exc}') from None
    physics = entry.get('physics')
    if world == WorldKind.PHYSICS.value:
        physics = physics_from_dict(physics, f'{where} physics')
    elif physics is not None:
        raise ValueError(f'{where}: physics settings for the {world} world')
    planner = entry.get('planner', {})
    from ..core.control.config import names
    if not isinstance(planner, dict):
        raise ValueError(f'{where} planner: a mapping of planner settings, got {planner!r}')
    unknown = sorted(set(planner) - set(names()))
    if unknown:
        raise ValueError(f'{where} planner: not planner settings: {unknown}')
    seconds = []
    for key in ('case_s', 'two_winding_case_s'):
        value = entry.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not np.isfinite(value) or value <= 0:
            raise ValueError(f'{where}: {key} must be seconds > 0, got {value!r}')
        seconds.append(float(value))
    return ModelProfile(str(entry.get('name', world)), world, physics, dict(planner), *seconds)


def read_model_profile(path: str | Path) -> ModelProfile:
    """The profile in the model file at ``path``, from its header alone (no arrays read:
    the planner needs it before it declares its settings); ValueError naming the file."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(str(data['header']))
    except Exception as exc:                       # noqa: BLE001 (one line names the file)
        raise ValueError(f'{path}: no readable model header ({type(exc).__name__})') from None
    if not isinstance(header, dict):
        raise ValueError(f'{path}: no readable model header')
    return model_profile(header, str(path))
