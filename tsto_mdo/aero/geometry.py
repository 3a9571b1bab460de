"""Everything the aerodynamic model needs to know about the vehicle's shape.

Built from the vehicle model's outputs (planform, vertical tail, fuselage body
shape); the aero back ends and drag build-ups read only this object.
"""
from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import dataclass

import numpy as np

from .. import names
from ..physics.planform import Planform, planform_properties
from ..physics.shapes import BodyShape, Fairing, LiftingSurface


@dataclass(frozen=True)
class AeroGeometry:
    # wing panels, inboard to outboard (span counts both halves; sweeps in rad)
    root_chords: np.ndarray
    tip_chords: np.ndarray
    spans: np.ndarray
    le_sweeps: np.ndarray
    thickness_to_chord: np.ndarray
    le_radius_to_chord: np.ndarray
    max_thickness_location: np.ndarray
    # vertical tail (single surface)
    vt_root_chord: float
    vt_tip_chord: float
    vt_span: float
    vt_le_sweep: float
    vt_thickness_to_chord: float
    body: BodyShape
    # nose-cap radius [m] of a blunted nose (0 = the sharp tangent ogive): its bluntness drag
    nose_radius: float = 0.0
    # wing placement: theoretical root trailing edge ahead of the fuselage base [m] (0 = flush);
    # the lattice, the body plate and the vehicle area distribution of the wave drag all read it
    wing_root_te_to_base: float = 0.0
    # the vertical tail's arrangement: identical fins, cant from vertical [rad], section,
    # blunt trailing-edge base, root trailing edge ahead of the base, lateral root station
    vt_count: int = 1
    vt_cant: float = 0.0
    vt_section: str = "naca"
    vt_base_thickness_to_chord: float = 0.0
    vt_root_te_to_base: float = 0.0
    vt_lateral_position: float = 0.0
    # further lifting surfaces (horizontal tails, canards, more fins) and fairings or pods
    surfaces: tuple[LiftingSurface, ...] = ()
    fairings: tuple[Fairing, ...] = ()
    # excrescence and protuberance drag, a fraction of the friction drag
    excrescence_fraction: float = 0.0
    # nozzle exit area of all engines [m^2]: the part of the base the plume covers in powered flight
    nozzle_exit_area: float = 0.0
    # reference area [m^2], span and chord [m] of the coefficients (0 = the wing's)
    reference_area: float = 0.0
    reference_span: float = 0.0
    reference_chord: float = 0.0

    @property
    def planform(self) -> Planform:
        return planform_properties(self.root_chords, self.tip_chords, self.spans, self.le_sweeps,
                                   self.thickness_to_chord, self.le_radius_to_chord)

    @property
    def vertical_tail(self) -> LiftingSurface:
        """The vertical tail of the ``vt_*`` fields as a :class:`LiftingSurface`."""
        return LiftingSurface(role="vertical_fin", root_chord=self.vt_root_chord, tip_chord=self.vt_tip_chord,
                              span=self.vt_span, le_sweep=self.vt_le_sweep,
                              thickness_to_chord=self.vt_thickness_to_chord, count=self.vt_count,
                              cant=self.vt_cant, section=self.vt_section,
                              base_thickness_to_chord=self.vt_base_thickness_to_chord,
                              root_te_to_base=self.vt_root_te_to_base,
                              lateral_position=self.vt_lateral_position)

    @property
    def tail_surfaces(self) -> tuple[LiftingSurface, ...]:
        """Every lifting surface but the wing: the vertical tail first, then ``surfaces``.
        The one list the friction, base, wave drag and lattice code iterate over."""
        return (self.vertical_tail,) + tuple(self.surfaces)

    @property
    def s_ref(self) -> float:
        """Reference area of the coefficients [m^2]: the case's, or the wing planform area."""
        return float(self.reference_area) if self.reference_area > 0 else float(self.planform.area)

    @property
    def b_ref(self) -> float:
        return float(self.reference_span) if self.reference_span > 0 else float(self.planform.span)

    @property
    def c_ref(self) -> float:
        return float(self.reference_chord) if self.reference_chord > 0 else float(self.planform.mac)

    @property
    def wing_apex_x(self) -> float:
        """Theoretical root leading edge, from the nose [m]."""
        return float(self.body.length - self.wing_root_te_to_base
                     - float(np.atleast_1d(self.root_chords)[0]))

    def fingerprint(self, *extra) -> str:
        """Hash of every field (nested dataclasses and tuples included) and of ``extra``:
        the one cache key of the aero code."""
        h = hashlib.sha1()
        _hash_value(h, self)
        h.update(repr(extra).encode())
        return h.hexdigest()


def _hash_value(h, value) -> None:
    """Feed ``value`` into the hash: dataclasses field by field, sequences item by item,
    strings by their text, numbers and arrays by their float64 bytes."""
    if dataclasses.is_dataclass(value):
        h.update(type(value).__name__.encode())
        for f in dataclasses.fields(value):
            h.update(f.name.encode())
            _hash_value(h, getattr(value, f.name))
    elif isinstance(value, str):
        h.update(b"s" + value.encode())
    elif isinstance(value, (tuple, list)) and (not value or not np.isscalar(value[0])
                                              or isinstance(value[0], str)):
        h.update(b"t%d" % len(value))
        for item in value:
            _hash_value(h, item)
    else:
        h.update(np.ascontiguousarray(np.asarray(value, float)).tobytes())


W = "first_stage.wing.panels[i]."  # the case keys the builder reads (tsto_mdo.names)
VT = "first_stage.vertical_tail."
SF = "first_stage.surfaces[i]."
FR = "first_stage.fairings[i]."
REFERENCE_KEYS = {"area": "first_stage.reference.area_m2", "span": "first_stage.reference.span_m",
                  "chord": "first_stage.reference.chord_m"}
# the discrete choices of the airframe (keyword arguments of aero_geometry; the
# Aerodynamics component's options of the same names)
LAYOUT_CHOICES = ("vt_count", "vt_section", "surface_roles", "surface_sections", "surface_counts",
                  "fairing_names", "fairing_counts", "own_reference")


def layout_choices(fs) -> dict:
    """The :data:`LAYOUT_CHOICES` of a case's first stage (tsto_mdo.case.FirstStage): the fin
    count and section, each surface's role, section and count, each fairing's name and count,
    and which reference dimensions the case gives (> 0; the others are the wing's)."""
    ref = fs.reference
    return {"vt_count": fs.vertical_tail.count, "vt_section": fs.vertical_tail.section,
            "surface_roles": tuple(s.role for s in fs.surfaces),
            "surface_sections": tuple(s.section for s in fs.surfaces),
            "surface_counts": tuple(s.count for s in fs.surfaces),
            "fairing_names": tuple(f.name for f in fs.fairings),
            "fairing_counts": tuple(f.count for f in fs.fairings),
            "own_reference": tuple(k for k, v in (("area", ref.area_m2), ("span", ref.span_m),
                                                   ("chord", ref.chord_m)) if v > 0)}


def aero_geometry(value, body: BodyShape, *, wing_root_te_to_base: float, nozzle_exit_area: float = 0.0,
                  vt_count: int = 1, vt_section: str = "naca", surface_roles=(), surface_sections=(),
                  surface_counts=(), fairing_names=(), fairing_counts=(), own_reference=()) -> AeroGeometry:
    """The one builder of :class:`AeroGeometry`: ``value(key)`` gives a case key's value in the
    key's units (an array over items for a ``[i]`` key), from a case or from a model's
    inputs; ``body`` and the two model outputs (wing placement [m], nozzle exits of all
    engines [m^2]) complete it; the keywords are the discrete :data:`LAYOUT_CHOICES`.

    A single fin stands on the centreline, uncanted (the symmetric lattice; the case loader
    refuses other values): held there, so that a finite-difference step of its cant or
    lateral position (inputs for a pair's) cannot move it off. A reference dimension not in
    ``own_reference`` is 0 (the wing's), so that a step off 0 cannot make a 1e-6 m^2 area.
    """
    arr = lambda key: np.array(np.atleast_1d(value(key)), float)  # noqa: E731
    f = lambda key: float(arr(key)[0])  # noqa: E731
    vt_single = vt_count == 1
    return AeroGeometry(
        root_chords=arr(W + "root_chord_m"), tip_chords=arr(W + "tip_chord_m"), spans=arr(W + "span_m"),
        le_sweeps=np.radians(arr(W + "le_sweep_deg")), thickness_to_chord=arr(W + "thickness_to_chord"),
        le_radius_to_chord=arr(W + "le_radius_to_chord"), max_thickness_location=arr(W + "max_thickness_location"),
        vt_root_chord=f(VT + "root_chord_m"), vt_tip_chord=f(VT + "tip_chord_m"), vt_span=f(VT + "span_m"),
        vt_le_sweep=float(np.radians(f(VT + "le_sweep_deg"))), vt_thickness_to_chord=f(VT + "thickness_to_chord"),
        body=body, nose_radius=max(f("first_stage.fuselage.nose_radius_m"), 0.0),  # an FD step below 0
        wing_root_te_to_base=float(wing_root_te_to_base), vt_count=vt_count, vt_section=vt_section,
        vt_cant=0.0 if vt_single else float(np.radians(f(VT + "cant_deg"))),
        vt_base_thickness_to_chord=f(VT + "base_thickness_to_chord"), vt_root_te_to_base=f(VT + "root_te_to_base_m"),
        vt_lateral_position=0.0 if vt_single else f(VT + "lateral_position_m"),
        surfaces=_surfaces(arr, surface_roles, surface_sections, surface_counts),
        fairings=tuple(Fairing(name=name, count=count, length=float(arr(FR + "length_m")[i]),
                               wetted_area=float(arr(FR + "wetted_area_m2")[i]),
                               frontal_area=float(arr(FR + "frontal_area_m2")[i]),
                               base_area=float(arr(FR + "base_area_m2")[i]),
                               aft_end_to_base=float(arr(FR + "aft_end_to_base_m")[i]))
                       for i, (name, count) in enumerate(zip(fairing_names, fairing_counts))),
        nozzle_exit_area=float(nozzle_exit_area), excrescence_fraction=f("aero.excrescence_drag_fraction"),
        **{f"reference_{k}": f(key) if k in own_reference else 0.0 for k, key in REFERENCE_KEYS.items()})


def _surfaces(arr, roles, sections, counts) -> tuple[LiftingSurface, ...]:
    """The further lifting surfaces of :func:`aero_geometry` (a single fin held on the centreline)."""
    if not roles:
        return ()
    v = {k: arr(SF + k) for k in ("root_chord_m", "tip_chord_m", "span_m", "le_sweep_deg", "thickness_to_chord",
                                  "max_thickness_location", "base_thickness_to_chord", "cant_deg",
                                  "root_te_to_base_m", "lateral_position_m")}
    out = []
    for i, (role, section, count) in enumerate(zip(roles, sections, counts)):
        single = role == "vertical_fin" and count == 1
        out.append(LiftingSurface(
            role=role, section=section, count=count, root_chord=float(v["root_chord_m"][i]),
            tip_chord=float(v["tip_chord_m"][i]), span=float(v["span_m"][i]),
            le_sweep=float(np.radians(v["le_sweep_deg"][i])), thickness_to_chord=float(v["thickness_to_chord"][i]),
            max_thickness_location=float(v["max_thickness_location"][i]),
            base_thickness_to_chord=float(v["base_thickness_to_chord"][i]),
            cant=0.0 if single else float(np.radians(v["cant_deg"][i])),
            root_te_to_base=float(v["root_te_to_base_m"][i]),
            lateral_position=0.0 if single else float(v["lateral_position_m"][i])))
    return tuple(out)


def aero_geometry_from_case(config, body: BodyShape, *, nozzle_exit_area: float = 0.0) -> AeroGeometry:
    """AeroGeometry of a case config's first stage and a fuselage shape, by :func:`aero_geometry`
    (the builder the Aerodynamics component uses), the wing placed by the case's rule on its
    own planform; ``nozzle_exit_area``: the engines' exits [m^2] (0: no plume relief)."""
    return aero_geometry(lambda key: names.input_value(config, key), body,
                         wing_root_te_to_base=case_wing_root_te_to_base(config),
                         nozzle_exit_area=nozzle_exit_area, **layout_choices(config.first_stage))


def case_wing_root_te_to_base(config) -> float:
    """The case's wing placement rule evaluated on its own planform (as the geometry component does)."""
    from ..physics.geometry import wing_root_te_to_base
    fs = config.first_stage
    p = fs.wing.panels
    arr = lambda name: np.array([getattr(q, name) for q in p], float)  # noqa: E731
    pf = planform_properties(arr("root_chord_m"), arr("tip_chord_m"), arr("span_m"),
                             np.radians(arr("le_sweep_deg")))
    return float(wing_root_te_to_base(fs.fuselage.wing_position_reference, fs.fuselage.wing_position_to_base_m,
                                      pf.root_chord, pf.x_le_mac, pf.mac))
