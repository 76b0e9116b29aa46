"""Marker protocols as data: which markers a subject wears and where.

A protocol is a JSON file in this folder (``<name>.json``). Each marker names its body
side, the body segment it moves with, the skeleton point it is attached to (``anchor``),
the direction from that point to the skin (``direction``), an extra distance beyond the
skin (``offset_mm``) and the cluster mode Alg. 3 of Ye et al. (2016) uses for it
(Sec. III-C: "top" for heel, toe and shoulder markers, "bottom" for hip markers,
"normal" otherwise).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from typing import Literal, get_args

Side = Literal["R", "L"]
ClusterMode = Literal["normal", "top", "bottom"]
Anchor = Literal["shoulder", "hip", "knee", "ankle", "heel", "toe5"]
Direction = Literal["up", "lateral", "posterior"]
Segment = Literal["trunk", "pelvis", "thigh", "shank", "foot"]


class ProtocolError(ValueError):
    """Raised when a protocol name is unknown or its file is malformed."""


@dataclass(frozen=True)
class MarkerSpec:
    """One marker of a protocol (see the module docstring for the fields)."""

    name: str
    side: Side
    segment: Segment
    anchor: Anchor
    direction: Direction
    offset_mm: float
    cluster_mode: ClusterMode
    landmark: str


@dataclass(frozen=True)
class MarkerProtocol:
    """A named, ordered set of markers."""

    name: str
    description: str
    markers: tuple[MarkerSpec, ...]

    @property
    def marker_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.markers)


def available_protocols() -> tuple[str, ...]:
    """Names of the protocols shipped in this package, sorted."""
    files = resources.files(__package__).iterdir()
    return tuple(sorted(f.name[: -len(".json")] for f in files if f.name.endswith(".json")))


def load_protocol(name: str) -> MarkerProtocol:
    """Load a marker protocol by name.

    Parameters
    ----------
    name : str
        Protocol name, e.g. ``"sagittal-12"``.

    Returns
    -------
    MarkerProtocol

    Raises
    ------
    ProtocolError
        If no such protocol exists or a field has an invalid value.

    Examples
    --------
    >>> p = load_protocol("sagittal-12")
    >>> p.marker_names[:2], p.markers[1].cluster_mode
    (('R_SHO', 'R_HIP'), 'bottom')
    """
    if name not in available_protocols():
        raise ProtocolError(f"unknown protocol {name!r}; available: {available_protocols()}")
    text = resources.files(__package__).joinpath(f"{name}.json").read_text(encoding="utf-8")
    data = json.loads(text)
    markers = tuple(_parse_marker(name, raw) for raw in data["markers"])
    names = [m.name for m in markers]
    if len(set(names)) != len(names):
        raise ProtocolError(f"protocol {name!r} repeats a marker name: {names}")
    return MarkerProtocol(name=data["name"], description=data["description"], markers=markers)


_CHOICES = {
    "side": Side,
    "segment": Segment,
    "anchor": Anchor,
    "direction": Direction,
    "cluster_mode": ClusterMode,
}


def _parse_marker(protocol: str, raw: dict[str, object]) -> MarkerSpec:
    for field, literal in _CHOICES.items():
        if raw.get(field) not in get_args(literal):
            raise ProtocolError(
                f"protocol {protocol!r}, marker {raw.get('name')!r}: {field} must be one of "
                f"{get_args(literal)}, got {raw.get(field)!r}"
            )
    offset = raw.get("offset_mm", 0.0)
    if not isinstance(offset, (int, float)) or offset < 0:
        raise ProtocolError(f"protocol {protocol!r}: offset_mm must be >= 0, got {offset!r}")
    return MarkerSpec(
        name=str(raw["name"]),
        side=raw["side"],  # type: ignore[arg-type]
        segment=raw["segment"],  # type: ignore[arg-type]
        anchor=raw["anchor"],  # type: ignore[arg-type]
        direction=raw["direction"],  # type: ignore[arg-type]
        offset_mm=float(offset),
        cluster_mode=raw["cluster_mode"],  # type: ignore[arg-type]
        landmark=str(raw.get("landmark", "")),
    )
