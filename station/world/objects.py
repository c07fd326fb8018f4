"""SDFormat text for the scene objects whose sizes come from the scenario.

Each function returns a complete SDFormat 1.9 document holding one model with one link named
``body``, for ``Parser.AddModelsFromString(sdf, "sdf")``. Conventions shared by all of them:

- Units: metres, kilograms, pascals, seconds.
- The ``body`` frame sits at the object's geometric centre, axes along its edges (a bar: its axis
  along ``y``). Extra frames are named in each function's docstring.
- Every collision geometry carries hydroelastic proximity properties (compliant or rigid, see each
  function), Drake's ``hunt_crossley_dissipation`` (used by the "lagged" and "similar" discrete
  approximations) and ``relaxation_time`` (used by "sap").
- Hydroelastic modulus, our reading: a compliant body's pressure rises linearly from 0 at its
  surface to the modulus ``E`` at its deepest point (depth ``H``, half its smallest dimension for a
  box), so its normal stiffness per unit area is ``E / H``. Choose ``E`` so that ``E / H`` matches
  the real part's stiffness per unit area.
- Nothing here welds or places anything: the station does (it welds tables and obstacles to the
  world, leaves boxes free and holds bars with its tools).

Bad arguments raise ``ValueError`` naming the argument and showing its value.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from coupled_dmp.controllers.validation import (
    require,
    require_in_unit_interval,
    require_non_negative,
    require_positive,
)

__all__ = [
    "DEFAULT_BOX_FRICTION",
    "DEFAULT_BOX_MODULUS_PA",
    "DEFAULT_TABLE_FRICTION",
    "bar_sdf",
    "box_obstacle_sdf",
    "box_sdf",
    "sphere_obstacle_sdf",
    "table_sdf",
]

# Soft like a cardboard wall that gives under a squeeze: for the scenario's 0.3 x 0.3 x 0.2 m box
# (H = 0.1 m) this gives E / H = 1e7 N/m^3, i.e. 5e4 N/m under a pad of radius 0.04 m, so a 30 N
# squeeze sinks the pad 0.6 mm. docs/station_layout.md gives the stiffness the pad meets on it;
# the bimanual-lift scenario (station/scenario/scenarios.yaml) lifts it by friction alone.
DEFAULT_BOX_MODULUS_PA: float = 1.0e6
# Cardboard on the pads' rubber or on another box: about 0.9 (Drake combines two friction
# coefficients as 2 mu1 mu2 / (mu1 + mu2), so rubber pads at 1.0 give 0.95 on the box).
DEFAULT_BOX_FRICTION: float = 0.9
# Laminated wood or painted steel table top.
DEFAULT_TABLE_FRICTION: float = 0.5

# Dissipation for every geometry made here (s/m and s), as on the arm and tools. Under "sap" the
# damping is relaxation_time * stiffness: for a pad on a 1 kg box (~5e4 N/m) a damping ratio of
# about 2, so squeezes settle without ringing.
_HUNT_CROSSLEY_DISSIPATION_S_PER_M = 5.0
_RELAXATION_TIME_S = 0.02
# A bar is aluminium tube: stiff, like the arm's shell (models/iiwa14.sdf).
_BAR_MODULUS_PA = 1.0e8
_BAR_FRICTION = 0.5
_OBSTACLE_FRICTION = 0.5

_NAME_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SDF_HEADER = '<?xml version="1.0"?>\n<sdf version="1.9" xmlns:drake="http://drake.mit.edu">\n'


# ------------------------------------------------------------------------------------------------
# Public builders.


def table_sdf(
    name: str,
    size_xyz_m: Sequence[float],
    mass_kg: float = 30.0,
    friction: float = DEFAULT_TABLE_FRICTION,
    color_rgba: Sequence[float] = (0.55, 0.42, 0.3, 1.0),
) -> str:
    """A table top: one solid box ``size_xyz_m`` (x, y, z extents, m), rigid hydroelastic.

    Rigid, because a table is far stiffer than the cardboard boxes and arm shells that touch it;
    every one of those is compliant, so each contact with the table is hydroelastic. The station
    welds the table, so ``mass_kg`` only matters if it does not.

    Frames: ``body`` at the box centre; ``top_center`` at the centre of the top face (``z`` up),
    where objects are set down.
    """
    model_name = _require_name("name", name)
    size = _require_size_xyz("size_xyz_m", size_xyz_m)
    mass = require_positive("mass_kg", mass_kg)
    material = _ContactMaterial(
        hydroelastic_modulus_pa=None,
        mu_dynamic=require_non_negative("friction", friction),
    )
    color = _require_color("color_rgba", color_rgba)
    link = _link_xml(
        _box_inertia(mass, size),
        [_shape_element("top", _box_geometry(size), material, color)],
    )
    frames = _frame_xml("top_center", (0.0, 0.0, size[2] / 2.0))
    return _model_xml(model_name, link + frames)


def box_sdf(
    name: str,
    size_xyz_m: Sequence[float],
    mass_kg: float,
    hydroelastic_modulus_pa: float = DEFAULT_BOX_MODULUS_PA,
    friction: float = DEFAULT_BOX_FRICTION,
    color_rgba: Sequence[float] = (0.72, 0.55, 0.35, 1.0),
) -> str:
    """A free, soft, cardboard-like box of extents ``size_xyz_m`` (m), compliant hydroelastic.

    ``mass_kg`` is spread uniformly. ``hydroelastic_modulus_pa`` (Pa) sets its softness: normal
    stiffness per unit area is modulus / (half the smallest extent); see
    ``DEFAULT_BOX_MODULUS_PA``. ``friction`` is used for both the static and the dynamic
    coefficient (under "sap" only the dynamic one acts).

    Frames: ``body`` at the box centre, axes along its edges.
    """
    model_name = _require_name("name", name)
    size = _require_size_xyz("size_xyz_m", size_xyz_m)
    mass = require_positive("mass_kg", mass_kg)
    material = _ContactMaterial(
        hydroelastic_modulus_pa=require_positive(
            "hydroelastic_modulus_pa", hydroelastic_modulus_pa
        ),
        mu_dynamic=require_non_negative("friction", friction),
    )
    color = _require_color("color_rgba", color_rgba)
    link = _link_xml(
        _box_inertia(mass, size),
        [_shape_element("box", _box_geometry(size), material, color)],
    )
    return _model_xml(model_name, link)


def bar_sdf(
    name: str,
    length_m: float,
    radius_m: float,
    mass_kg: float,
    grip_inset_m: float = 0.03,
    color_rgba: Sequence[float] = (0.6, 0.62, 0.66, 1.0),
) -> str:
    """A rigid round bar along its local ``y`` axis for two-arm carrying.

    A solid cylinder of ``length_m`` and ``radius_m`` (m) and uniform ``mass_kg``, compliant
    hydroelastic with a stiff modulus (1e8 Pa, aluminium tube, like the arm's shell) so that it
    also makes hydroelastic contact with rigid obstacles.

    Frames: ``body`` at the bar's centre, the bar's axis along ``y``. ``left_grip`` at
    ``y = +(length_m / 2 - grip_inset_m)`` and ``right_grip`` at ``y = -(length_m / 2 -
    grip_inset_m)``, both oriented like ``body``: the grip points near the ends, inset so that a
    grip tool's jaws (0.05 m wide along ``y``) stay on the bar. Welding ``left_grip`` to a grip
    tool's ``grip_frame`` lays the bar between its jaws. Left is ``+y``, as for arms facing
    ``+x``. The jaws of models/tools/grip.sdf clear bars of radius below 0.03 m.
    """
    model_name = _require_name("name", name)
    length = require_positive("length_m", length_m)
    radius = require_positive("radius_m", radius_m)
    mass = require_positive("mass_kg", mass_kg)
    inset = require_non_negative("grip_inset_m", grip_inset_m)
    if inset >= length / 2.0:
        raise ValueError(
            f"grip_inset_m must be < length_m / 2 = {length / 2.0!r}, got {grip_inset_m!r}"
        )
    color = _require_color("color_rgba", color_rgba)
    material = _ContactMaterial(
        hydroelastic_modulus_pa=_BAR_MODULUS_PA,
        mu_dynamic=_BAR_FRICTION,
        mesh_resolution_hint_m=radius,
    )
    axial = mass * radius**2 / 2.0
    transverse = mass * (3.0 * radius**2 + length**2) / 12.0
    # SDFormat cylinders run along z; a roll of +90 deg lays this one along y.
    link = _link_xml(
        _Inertia(mass, transverse, axial, transverse),
        [
            _shape_element(
                "bar",
                _cylinder_geometry(radius, length),
                material,
                color,
                rpy=(math.pi / 2.0, 0.0, 0.0),
            )
        ],
    )
    grip_y = length / 2.0 - inset
    frames = _frame_xml("left_grip", (0.0, grip_y, 0.0)) + _frame_xml(
        "right_grip", (0.0, -grip_y, 0.0)
    )
    return _model_xml(model_name, link + frames)


def sphere_obstacle_sdf(
    name: str,
    radius_m: float,
    mass_kg: float = 1.0,
    color_rgba: Sequence[float] = (0.85, 0.2, 0.2, 0.6),
) -> str:
    """A spherical obstacle of ``radius_m`` (m), rigid hydroelastic.

    Rigid, because an obstacle is something the arms avoid, not something that gives way; every
    arm link and tool is compliant, so touching it still gives a hydroelastic contact. The station
    welds obstacles, so ``mass_kg`` only matters if it does not. Half-transparent by default so
    that what is behind it stays visible.

    Frames: ``body`` at the sphere's centre.
    """
    model_name = _require_name("name", name)
    radius = require_positive("radius_m", radius_m)
    mass = require_positive("mass_kg", mass_kg)
    color = _require_color("color_rgba", color_rgba)
    material = _ContactMaterial(
        hydroelastic_modulus_pa=None,
        mu_dynamic=_OBSTACLE_FRICTION,
        mesh_resolution_hint_m=radius / 4.0,
    )
    moment = 0.4 * mass * radius**2
    link = _link_xml(
        _Inertia(mass, moment, moment, moment),
        [_shape_element("sphere", _sphere_geometry(radius), material, color)],
    )
    return _model_xml(model_name, link)


def box_obstacle_sdf(
    name: str,
    size_xyz_m: Sequence[float],
    mass_kg: float = 1.0,
    color_rgba: Sequence[float] = (0.85, 0.2, 0.2, 0.6),
) -> str:
    """A box obstacle of extents ``size_xyz_m`` (m), rigid hydroelastic (see
    ``sphere_obstacle_sdf`` for why rigid and about ``mass_kg``).

    Frames: ``body`` at the box centre, axes along its edges.
    """
    model_name = _require_name("name", name)
    size = _require_size_xyz("size_xyz_m", size_xyz_m)
    mass = require_positive("mass_kg", mass_kg)
    color = _require_color("color_rgba", color_rgba)
    material = _ContactMaterial(hydroelastic_modulus_pa=None, mu_dynamic=_OBSTACLE_FRICTION)
    link = _link_xml(
        _box_inertia(mass, size),
        [_shape_element("box", _box_geometry(size), material, color)],
    )
    return _model_xml(model_name, link)


# ------------------------------------------------------------------------------------------------
# The shared XML pieces.


@dataclass(frozen=True)
class _Inertia:
    """Mass (kg) and principal moments (kg m^2) about the body origin, which is the centre of
    mass for every object made here."""

    mass_kg: float
    ixx: float
    iyy: float
    izz: float


@dataclass(frozen=True)
class _ContactMaterial:
    """Hydroelastic proximity properties of one collision geometry.

    ``hydroelastic_modulus_pa=None`` makes it rigid hydroelastic. ``mesh_resolution_hint_m`` is
    required by Drake for compliant or rigid spheres, cylinders and capsules (not boxes).
    ``mu_static`` defaults to ``mu_dynamic``.
    """

    hydroelastic_modulus_pa: float | None
    mu_dynamic: float
    mu_static: float | None = None
    mesh_resolution_hint_m: float | None = None


def _box_inertia(mass_kg: float, size: tuple[float, float, float]) -> _Inertia:
    x, y, z = size
    return _Inertia(
        mass_kg,
        mass_kg * (y**2 + z**2) / 12.0,
        mass_kg * (x**2 + z**2) / 12.0,
        mass_kg * (x**2 + y**2) / 12.0,
    )


def _box_geometry(size: tuple[float, float, float]) -> str:
    return f"<box><size>{size[0]!r} {size[1]!r} {size[2]!r}</size></box>"


def _cylinder_geometry(radius_m: float, length_m: float) -> str:
    return f"<cylinder><radius>{radius_m!r}</radius><length>{length_m!r}</length></cylinder>"


def _sphere_geometry(radius_m: float) -> str:
    return f"<sphere><radius>{radius_m!r}</radius></sphere>"


def _proximity_xml(material: _ContactMaterial) -> str:
    if material.hydroelastic_modulus_pa is None:
        lines = ["<drake:rigid_hydroelastic/>"]
    else:
        lines = [
            "<drake:compliant_hydroelastic/>",
            "<drake:hydroelastic_modulus>"
            f"{material.hydroelastic_modulus_pa!r}</drake:hydroelastic_modulus>",
        ]
    if material.mesh_resolution_hint_m is not None:
        lines.append(
            "<drake:mesh_resolution_hint>"
            f"{material.mesh_resolution_hint_m!r}</drake:mesh_resolution_hint>"
        )
    mu_static = material.mu_dynamic if material.mu_static is None else material.mu_static
    lines += [
        "<drake:hunt_crossley_dissipation>"
        f"{_HUNT_CROSSLEY_DISSIPATION_S_PER_M!r}</drake:hunt_crossley_dissipation>",
        f"<drake:relaxation_time>{_RELAXATION_TIME_S!r}</drake:relaxation_time>",
        f"<drake:mu_dynamic>{material.mu_dynamic!r}</drake:mu_dynamic>",
        f"<drake:mu_static>{mu_static!r}</drake:mu_static>",
    ]
    body = "".join(f"          {line}\n" for line in lines)
    return f"        <drake:proximity_properties>\n{body}        </drake:proximity_properties>\n"


def _shape_element(
    shape_name: str,
    geometry: str,
    material: _ContactMaterial,
    color_rgba: tuple[float, float, float, float],
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> str:
    """A collision and a visual element of the same geometry, centred on the body origin."""
    pose = f"        <pose>0 0 0 {rpy[0]!r} {rpy[1]!r} {rpy[2]!r}</pose>\n"
    color = " ".join(repr(c) for c in color_rgba)
    return (
        f'      <collision name="{shape_name}">\n{pose}'
        f"        <geometry>{geometry}</geometry>\n"
        f"{_proximity_xml(material)}"
        "      </collision>\n"
        f'      <visual name="{shape_name}">\n{pose}'
        f"        <geometry>{geometry}</geometry>\n"
        f"        <material><diffuse>{color}</diffuse></material>\n"
        "      </visual>\n"
    )


def _link_xml(inertia: _Inertia, shape_elements: list[str]) -> str:
    inertial = (
        "      <inertial>\n"
        f"        <mass>{inertia.mass_kg!r}</mass>\n"
        f"        <inertia><ixx>{inertia.ixx!r}</ixx><ixy>0</ixy><ixz>0</ixz>"
        f"<iyy>{inertia.iyy!r}</iyy><iyz>0</iyz><izz>{inertia.izz!r}</izz></inertia>\n"
        "      </inertial>\n"
    )
    return '    <link name="body">\n' + inertial + "".join(shape_elements) + "    </link>\n"


def _frame_xml(frame_name: str, xyz: tuple[float, float, float]) -> str:
    return (
        f'    <frame name="{frame_name}" attached_to="body">\n'
        f'      <pose relative_to="body">{xyz[0]!r} {xyz[1]!r} {xyz[2]!r} 0 0 0</pose>\n'
        "    </frame>\n"
    )


def _model_xml(model_name: str, contents: str) -> str:
    return f'{_SDF_HEADER}  <model name="{model_name}">\n{contents}  </model>\n</sdf>\n'


# ------------------------------------------------------------------------------------------------
# Argument checks (``coupled_dmp.controllers.validation``): each raises ValueError naming the
# argument and showing the value. The station's calls pass values the scenario checked already;
# these checks serve other callers of the public builders.


def _as_items(argument: str, value: object, count: int, meaning: str) -> tuple[object, ...]:
    """``value`` as a tuple of ``count`` entries (any non-string iterable: list, tuple, array)."""
    try:
        items = tuple(value) if not isinstance(value, (str, bytes)) else None
    except TypeError:
        items = None
    require(items is not None and len(items) == count, argument, value, meaning)
    return items


def _require_size_xyz(argument: str, value: object) -> tuple[float, float, float]:
    items = _as_items(argument, value, 3, "three extents (x, y, z) in m")
    x, y, z = (require_positive(f"{argument}[{i}]", v) for i, v in enumerate(items))
    return x, y, z


def _require_color(argument: str, value: object) -> tuple[float, float, float, float]:
    items = _as_items(argument, value, 4, "four numbers (r, g, b, a) in [0, 1]")
    r, g, b, a = (require_in_unit_interval(f"{argument}[{i}]", v) for i, v in enumerate(items))
    return r, g, b, a


def _require_name(argument: str, value: object) -> str:
    require(isinstance(value, str) and _NAME_PATTERN.fullmatch(value) is not None, argument,
            value, "a model name of letters, digits and '_' (not starting with a digit)")
    return value
