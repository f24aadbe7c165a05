"""What a robot description may hold: its size, and every number finite and in range for its role.

The checks run where numbers enter, before Pinocchio builds a model (URDF numbers, with the joint
or link, the attribute and the value in the message) and on the model built (any source). The
limits and their reasons: docs/guarantees.md.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator

import numpy as np
import pinocchio as pin

from fta.errors import RobotError

MAX_TAGS = 200_000
"""Most XML tags (``<`` characters) in one description file: bounds parsing time and memory."""
MAX_DEPTH = 300
"""Deepest nesting of XML elements (MJCF bodies nest once per joint)."""
MAX_LINKS = 1000
"""Most links (MJCF: bodies) and most joints of any type in a description."""
MAX_DOF = 150
"""Most degrees of freedom in a description, so the longest chain: Pinocchio's data for a model
grows as the cube of its degrees of freedom (150: 0.2 GB; 400: 4 GB)."""
MAX_LENGTH = 1e6
"""Largest magnitude of a length (m): an origin, a prismatic limit, a geometry size."""
MIN_ARM_LENGTH = 1e-9
"""Smallest characteristic length of an arm that has lengths at all (m)."""
MAX_ANGLE = 1e16
"""Largest magnitude of an angle (rad): an rpy, a revolute limit. SDF writes +-1e16 for an
unlimited joint (it acts as a full turn); beyond, a double cannot hold an angle to a turn."""
AXIS_RANGE = (1e-150, 1e150)
"""The largest component of a joint axis must lie in this range: its squared length is then a
normal double, so normalising it loses no precision (``0 0 1e-320`` and ``1e300 0 0`` do not)."""
MAX_MASS = 1e6
"""Largest mass of one link (kg)."""
MAX_INERTIA = 1e12
"""Largest magnitude of an inertia entry of one link (kg m^2)."""

_MOVABLE_DOF = {"revolute": 1, "continuous": 1, "prismatic": 1, "planar": 3, "floating": 6}
#: A number as urdfdom reads one; also NaN and inf, which it refuses and fta names as not finite.
_NUMBER = re.compile(r"[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|nan|inf|infinity)", re.IGNORECASE)
_SHOWN = 40  # characters of a value or name quoted in a message


def _e(x: float) -> str:
    """1e6, 1e-150: a power of ten as written in the docs."""
    return f"{x:.0e}".replace("e+0", "e").replace("e+", "e").replace("e-0", "e-")


def _quote(text: str) -> str:
    return text if len(text) <= _SHOWN else text[:_SHOWN] + "..."


def _length(x: float) -> str | None:
    return None if abs(x) <= MAX_LENGTH else f"a length must be within +-{_e(MAX_LENGTH)} m"


def _size(x: float) -> str | None:
    return None if 0.0 <= x <= MAX_LENGTH else f"a size must be within [0, {_e(MAX_LENGTH)}] m"


def _angle(x: float) -> str | None:
    return None if abs(x) <= MAX_ANGLE else f"an angle must be within +-{_e(MAX_ANGLE)} rad"


def _revolute_limit(x: float) -> str | None:
    return None if abs(x) <= MAX_ANGLE else (
        f"a revolute limit must be within +-{_e(MAX_ANGLE)} rad (an unlimited joint is continuous)")


def _mass(x: float) -> str | None:
    return None if 0.0 <= x <= MAX_MASS else f"a mass must be within [0, {_e(MAX_MASS)}] kg"


def _inertia(x: float) -> str | None:
    return None if abs(x) <= MAX_INERTIA else (
        f"an inertia entry must be within +-{_e(MAX_INERTIA)} kg m^2")


def _rate(x: float) -> str | None:
    return None if x >= 0.0 else "it must be >= 0"


def _any(x: float) -> str | None:
    return None


Check = Callable[[float], "str | None"]
#: (element tag, attribute) -> (how many numbers, the check of each). Unlisted ones: finite.
_ROLES: dict[tuple[str, str], tuple[int, Check]] = {
    ("origin", "xyz"): (3, _length), ("origin", "rpy"): (3, _angle),
    ("limit", "effort"): (1, _rate), ("limit", "velocity"): (1, _rate),
    ("mass", "value"): (1, _mass),
    **{("inertia", a): (1, _inertia) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")},
    ("box", "size"): (3, _size), ("cylinder", "radius"): (1, _size),
    ("cylinder", "length"): (1, _size), ("capsule", "radius"): (1, _size),
    ("capsule", "length"): (1, _size), ("sphere", "radius"): (1, _size),
    ("mesh", "scale"): (3, _length), ("color", "rgba"): (4, _any),
    **{("limit", a): (1, _any) for a in ("acceleration", "deceleration", "jerk")},
    ("dynamics", "damping"): (1, _any), ("dynamics", "friction"): (1, _any),
    ("calibration", "rising"): (1, _any), ("calibration", "falling"): (1, _any),
    ("mimic", "multiplier"): (1, _any), ("mimic", "offset"): (1, _any),
    **{("safety_controller", a): (1, _any)
       for a in ("soft_lower_limit", "soft_upper_limit", "k_position", "k_velocity")},
}


def check_size(root: ET.Element, where: str) -> None:
    """Refuse a URDF nested deeper, or with more links, joints or degrees of freedom, than fta
    handles (before Pinocchio builds a model of it)."""
    check_depth(root, where)
    joints = root.findall("joint")
    dof = sum(_MOVABLE_DOF.get(str(j.get("type")), 0) for j in joints)
    _check_counts(where, links=len(root.findall("link")), joints=len(joints), dof=dof)


def check_tags(text: str, where: str) -> None:
    """Refuse a description file of more than :data:`MAX_TAGS` tags before parsing it."""
    tags = text.count("<")
    if tags > MAX_TAGS:
        raise RobotError(f"{where} holds {tags:,} XML tags; fta reads descriptions of at most "
                         f"{MAX_TAGS:,}", robot=where)


def check_depth(root: ET.Element, where: str) -> None:
    """Refuse XML nested deeper than :data:`MAX_DEPTH` (parsers and writers recurse)."""
    stack = [(root, 1)]
    while stack:
        el, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise RobotError(f"{where} nests XML elements more than {MAX_DEPTH} deep; fta reads "
                             f"descriptions nested at most {MAX_DEPTH} deep", robot=where)
        stack.extend((c, depth + 1) for c in el)


def _check_counts(where: str, *, links: int, joints: int, dof: int) -> None:
    for what, count, most in (("degrees of freedom", dof, MAX_DOF), ("links", links, MAX_LINKS),
                              ("joints", joints, MAX_LINKS)):
        if count > most:
            raise RobotError(f"{where} has {count:,} {what}; fta handles descriptions of at most "
                             f"{most:,} {what} (and chains of at most {MAX_DOF} joints)",
                             robot=where)


def check_mjcf_size(root: ET.Element, where: str) -> None:
    """As :func:`check_size`, for an MJCF tree (bodies count as links)."""
    check_depth(root, where)
    dof = {"hinge": 1, "slide": 1, "ball": 3, "free": 6}
    joints = [j for j in root.iter("joint") if j.get("joint1") is None]
    total = sum(dof.get(str(j.get("type", "hinge")), 1) for j in joints)
    total += 6 * sum(1 for _ in root.iter("freejoint"))
    _check_counts(where, links=sum(1 for _ in root.iter("body")), joints=len(joints), dof=total)


def parse_numbers(text: str) -> list[float] | None:
    """The numbers of a URDF attribute as urdfdom reads them; ``None`` if one is not a number."""
    words = text.split()
    if not all(_NUMBER.fullmatch(w) for w in words):
        return None
    return [float(w) for w in words]


def check_urdf_numbers(root: ET.Element, where: str) -> None:
    """Every number of the URDF's joints, links and materials, for its role.

    Raises:
        RobotError: names the joint or link, the element, the attribute and the value.
    """
    for owner in root:
        if owner.tag not in ("joint", "link", "material"):
            continue
        name = str(owner.get("name"))
        jtype = owner.get("type") if owner.tag == "joint" else None
        label = f"{owner.tag} '{_quote(name)}'"
        for path, el in _elements(owner, ""):
            for attr, text in el.attrib.items():
                role = _role(el.tag, attr, jtype)
                if role is not None:
                    _check_value(where, label, path, attr, text, role,
                                 joint=name if jtype else None)


def _elements(el: ET.Element, path: str) -> Iterator[tuple[str, ET.Element]]:
    """(path, element) of every element below ``el``, iteratively (no recursion limit)."""
    stack = [(f"{path}{c.tag}", c) for c in reversed(el)]
    while stack:
        p, c = stack.pop()
        yield p, c
        stack.extend((f"{p}/{g.tag}", g) for g in reversed(c))


def _role(tag: str, attr: str, jtype: str | None) -> tuple[int, Check] | None:
    if tag == "limit" and attr in ("lower", "upper"):
        return (1, _length if jtype == "prismatic" else _revolute_limit)
    if tag == "axis" and attr == "xyz":
        return None  # checked by check_axis, for the joint's type
    return _ROLES.get((tag, attr))


def _check_value(where: str, label: str, path: str, attr: str, text: str,
                 role: tuple[int, Check], joint: str | None) -> None:
    count, check = role
    values = parse_numbers(text)
    shown = f"{label} has {path} {attr} '{_quote(text)}'"
    if values is None:
        bad = next(w for w in text.split() if not _NUMBER.fullmatch(w))
        why = f"'{_quote(bad)}' is not a number"
    elif len(values) != count:
        why = f"it needs {count} number{'s' if count > 1 else ''}"
    else:
        why = next((w for w in map(_finite_then(check), values) if w is not None), "")
        if not why:
            return
    raise RobotError(f"{where}: {shown}; {why}", robot=where, joint=joint)


def _finite_then(check: Check) -> Check:
    def both(x: float) -> str | None:
        return "it must be finite" if not math.isfinite(x) else check(x)
    return both


def check_axis(text: str, joint: str, jtype: str, where: str) -> None:
    """A joint axis: three finite numbers, not all zero, normalisable in double precision."""
    xyz = parse_numbers(text)
    movable = jtype in ("revolute", "continuous", "prismatic")
    if xyz is None or len(xyz) != 3 or not all(map(math.isfinite, xyz)) or (
            movable and not any(xyz)):
        need = "three finite numbers, not all zero" if movable else "three finite numbers"
        raise RobotError(f"{where}: joint '{_quote(joint)}' has axis '{_quote(text)}'; a {jtype} "
                         f"joint needs {need}", robot=where, joint=joint)
    big = max(map(abs, xyz))
    if movable and not AXIS_RANGE[0] <= big <= AXIS_RANGE[1]:
        raise RobotError(
            f"{where}: joint '{_quote(joint)}' has axis '{_quote(text)}'; its length cannot be "
            "normalised in double precision: write it with its largest component within "
            f"[{_e(AXIS_RANGE[0])}, {_e(AXIS_RANGE[1])}] (a unit vector is best)",
            robot=where, joint=joint)


def check_model(model: pin.Model, where: str) -> None:
    """What any source's model must satisfy: finite placements within reach, unit joint axes,
    limits and inertias in range. Composed placements and masses (fixed links merged) are
    bounded by the per-number limits times the number of frames (the triangle inequality).

    Raises:
        RobotError: names the joint or frame and the quantity.
    """
    _check_counts(where, links=0, joints=0, dof=model.nv)
    reach = MAX_LENGTH * max(1, model.nframes)
    for jid in range(1, model.njoints):
        name = model.names[jid]
        _check_placement(model.jointPlacements[jid], f"joint '{_quote(name)}'", reach, where)
        jm = model.joints[jid]
        if jm.nv == 1:
            _check_joint_axis(model, jid, where)
        inertia = model.inertias[jid]
        if not (math.isfinite(inertia.mass) and 0.0 <= inertia.mass <= MAX_MASS * model.nframes
                and np.isfinite(inertia.lever).all() and np.isfinite(inertia.inertia).all()):
            raise RobotError(f"{where}: the body of joint '{_quote(name)}' has mass "
                             f"{inertia.mass:g} or an inertia that is not finite; "
                             f"a mass must be within [0, {_e(MAX_MASS)}] kg", robot=where,
                             joint=name)
    for f in model.frames:
        _check_placement(f.placement, f"frame '{_quote(f.name)}'", reach, where)


def _check_placement(m: pin.SE3, label: str, reach: float, where: str) -> None:
    t, r = np.asarray(m.translation), np.asarray(m.rotation)
    if not (np.isfinite(t).all() and np.isfinite(r).all()):
        raise RobotError(f"{where}: {label} has a placement that is not finite", robot=where)
    if float(np.abs(t).max()) > reach:
        raise RobotError(f"{where}: {label} is placed {float(np.abs(t).max()):g} m from its "
                         f"parent; lengths must be within +-{_e(MAX_LENGTH)} m", robot=where)
    if not np.allclose(r.T @ r, np.eye(3), atol=1e-9):
        raise RobotError(f"{where}: {label} has a rotation that is not orthonormal (a zero or "
                         "denormal quaternion?)", robot=where)


def _check_joint_axis(model: pin.Model, jid: int, where: str) -> None:
    jm = model.joints[jid]
    data = jm.createData()
    jm.calc(data, pin.neutral(model))
    s = np.asarray(data.S).reshape(6)
    lin, ang = float(np.linalg.norm(s[:3])), float(np.linalg.norm(s[3:]))
    if not (abs(lin - 1.0) <= 1e-9 or abs(ang - 1.0) <= 1e-9):
        name = model.names[jid]
        raise RobotError(f"{where}: joint '{_quote(name)}' moves along an axis of length "
                         f"{max(lin, ang):g} once normalised; give it a unit axis (its largest "
                         f"component within [{_e(AXIS_RANGE[0])}, {_e(AXIS_RANGE[1])}])",
                         robot=where, joint=name)
    lo = float(model.lowerPositionLimit[jm.idx_q])
    hi = float(model.upperPositionLimit[jm.idx_q])
    prismatic = ang < 0.5
    bound = MAX_LENGTH if prismatic else MAX_ANGLE
    for side, x in (("lower", lo), ("upper", hi)):
        if math.isfinite(x) and abs(x) > bound and jm.nq == 1:
            unit = "m" if prismatic else "rad"
            raise RobotError(f"{where}: joint '{_quote(model.names[jid])}' has {side} limit "
                             f"{x:g} {unit}; limits must be within +-{_e(bound)} {unit}",
                             robot=where, joint=model.names[jid])
