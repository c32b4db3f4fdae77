"""skelpm: continuous levels of detail for animated, skinned glTF meshes, from Python.

Three calls over the C++ libraries (the same code as the ``pmbuild`` and ``pmeval`` tools)::

    import skelpm
    result = skelpm.build("hand.glb", "hand.pm.glb")           # a progressive-mesh container
    print(result.triangles_in, result.levels, result.warnings)
    pm = skelpm.open("hand.pm.glb")                             # its levels, as numpy arrays
    pm.set_level(pm.level_with_fraction(0.25))
    pm.indices, pm.positions, pm.joints, pm.weights
    figures = skelpm.evaluate("hand.glb", "hand.pm.glb")        # pmeval's figures as a dict

Errors raise :class:`skelpm.Error` with the message the tool prints (without its ``pmbuild: `` or
``pmeval: `` prefix). ``build`` and ``evaluate`` release the GIL while they work, so threads
(or a Dask worker's threads) build files side by side. ``python3 -m skelpm.batch`` builds a
folder on a Dask cluster with pmbuild's batch rules (see :mod:`skelpm.batch`).
"""
from __future__ import annotations

import dataclasses
import math
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np

from . import _skelpm
from ._skelpm import Domain, Error

__all__ = ["build", "open", "evaluate", "BuildResult", "Poses", "ProgressiveMesh", "Domain", "Error",
           "FORMAT_VERSION", "__version__"]
__version__ = "0.1.0"
FORMAT_VERSION: str = _skelpm.FORMAT_VERSION  # the container format this module writes, "major.minor"

PathLike = Union[str, "os.PathLike[str]"]


@dataclasses.dataclass(frozen=True)
class Poses:
    """The training poses, as pmbuild's options name them.

    frames: training frames per animation clip (``--frames``); extremes: ``"all"`` (6 poses turning
    every joint at once), ``"per-joint"`` (6 per joint) or ``"none"`` (``--extremes``);
    extreme_deg: their rotation in degrees (``--extreme-deg``); max_poses: cap on the poses, 0 =
    none (``--max-poses``); bind: train on the bind pose too (``--no-bind`` is ``bind=False``);
    bind_only: the bind pose alone (``--bind-only``).
    """

    frames: int = 8
    extremes: str = "all"
    extreme_deg: float = 15.0
    max_poses: int = 256
    bind: bool = True
    bind_only: bool = False

    @staticmethod
    def of(value: Union[None, "Poses", Mapping[str, Any], str]) -> "Poses":
        """A Poses from None (the defaults), a Poses, a dict of its fields, or "bind-only"."""
        if value is None:
            return Poses()
        if isinstance(value, Poses):
            return value
        if isinstance(value, str):
            if value == "bind-only":
                return Poses(bind_only=True)
            raise ValueError(f"poses: {value!r} (want a skelpm.Poses, a dict of its fields, or 'bind-only')")
        if isinstance(value, Mapping):
            unknown = set(value) - {f.name for f in dataclasses.fields(Poses)}
            if unknown:
                raise ValueError(f"poses: unknown field(s) {sorted(unknown)}")
            return Poses(**value)
        raise TypeError(f"poses: {type(value).__name__} (want a skelpm.Poses, a dict, or 'bind-only')")


@dataclasses.dataclass
class BuildResult:
    """What :func:`build` made: pmbuild's line and report as plain data.

    triangles_in: the finest level's triangles; triangles_out: those written (triangles_in for a
    container, the level's for ``ratio``/``target_tris``); triangles_coarsest: the base meshes;
    domains, levels (vertex splits over every domain), poses (training poses) and pose_text
    (pmbuild's description of them); warnings: everything the output does not keep, one string
    each, as pmbuild prints them after ``pmbuild: warning: INPUT: ``; timings: load_ms, build_ms,
    write_ms, total_ms; report: pmbuild's ``--report`` JSON as a dict (None with
    ``report=False``); line: pmbuild's line for the file (without ``pmbuild: ``).
    """

    input: str
    output: str
    triangles_in: int
    triangles_out: int
    triangles_coarsest: int
    domains: int
    levels: int
    poses: int
    pose_text: str
    warnings: List[str]
    timings: Dict[str, float]
    report: Optional[Dict[str, Any]]
    line: str

    def to_dict(self) -> Dict[str, Any]:
        """Every field as plain Python data (JSON-serialisable)."""
        return dataclasses.asdict(self)


_CHOICES = {
    "extremes": ("all", "per-joint", "none"),
    "placement": ("joint", "paper"),
    "combine": ("sum", "max"),
    "weights": ("optimal", "barycentric", "printed"),
}


def _choice(name: str, value: str) -> str:
    if value not in _CHOICES[name]:
        raise ValueError(f"{name}: {value!r} (one of {', '.join(_CHOICES[name])})")
    return value


def _build_args(ratio: Optional[float], lods: Optional[Sequence[float]], poses: Any, threads: int,
                target_tris: Optional[int], placement: str, combine: str, weights: str,
                memory_budget_mb: int, streamable: bool = False) -> Dict[str, Any]:
    """The options in the form the C++ side takes, checked as pmbuild checks its own."""
    if ratio is not None and target_tris is not None:
        raise ValueError("ratio and target_tris exclude each other")
    if ratio is not None and not (0.0 < float(ratio) <= 1.0):
        raise ValueError(f"ratio: {ratio} (want a fraction in (0, 1])")
    if target_tris is not None and int(target_tris) < 0:
        raise ValueError(f"target_tris: {target_tris} (want >= 0)")
    fractions = [float(f) for f in (lods or [])]
    for f in fractions:
        if not (0.0 < f < 1.0):
            raise ValueError(f"lods: {f} (want fractions in (0, 1))")
    p = Poses.of(poses)
    _choice("extremes", p.extremes)
    if not (0 <= p.frames <= 10000):
        raise ValueError(f"poses.frames: {p.frames} (want 0 .. 10000)")
    if not (0.0 <= p.extreme_deg <= 180.0):
        raise ValueError(f"poses.extreme_deg: {p.extreme_deg} (want 0 .. 180)")
    if p.max_poses < 0:
        raise ValueError(f"poses.max_poses: {p.max_poses} (want >= 0)")
    if not (0 <= int(threads) <= 1024):
        raise ValueError(f"threads: {threads} (want 0 .. 1024, 0 = every core)")
    if not (1 <= int(memory_budget_mb) <= (1 << 24)):
        raise ValueError(f"memory_budget_mb: {memory_budget_mb} (want 1 .. 16777216)")
    # pmbuild::Options' fields, as pmbuild's command line would give them.
    return dict(ratio=float(ratio or 0.0), target_tris=-1 if target_tris is None else int(target_tris),
                lods=",".join(repr(f) for f in fractions), frames=int(p.frames), extremes=p.extremes,
                extreme_deg=float(p.extreme_deg), max_poses=int(p.max_poses), no_bind=not p.bind,
                bind_only=bool(p.bind_only), placement=_choice("placement", placement),
                combine=_choice("combine", combine), weights=_choice("weights", weights), threads=int(threads),
                budget_mb=int(memory_budget_mb), streamable=bool(streamable))


def build(input: PathLike, output: PathLike, ratio: Optional[float] = None, lods: Optional[Sequence[float]] = None,
          poses: Union[None, Poses, Mapping[str, Any], str] = None, threads: int = 0,
          report: Union[bool, PathLike] = True, *, target_tris: Optional[int] = None, placement: str = "joint",
          combine: str = "sum", weights: str = "optimal", memory_budget_mb: int = 4096,
          streamable: bool = False) -> BuildResult:
    """Builds ``input`` (.glb/.gltf, skinned or static) into ``output``, as ``pmbuild -i INPUT -o OUTPUT``.

    Without ``ratio``/``target_tris`` the output is the progressive-mesh container (``lods`` adds
    discrete MSFT_lod levels at those fractions); with one it is a plain skinned glTF at that
    fraction or triangle count. ``poses`` picks the training poses (:class:`Poses`, a dict of its
    fields, or ``"bind-only"``); ``threads`` the build's threads (0 = every core; the output is
    the same bytes for any count). ``report``: True puts pmbuild's ``--report`` JSON in the
    result, a path also writes it there (committed together with the output), False skips it.
    placement, combine, weights, memory_budget_mb and streamable are pmbuild's ``--placement``,
    ``--combine``, ``--weights``, ``--memory-budget`` and ``--streamable`` (the container laid out
    to stream, format 3.0).

    The output (and report) are written atomically: on any error nothing is left at either path.
    Raises :class:`Error` with pmbuild's message; the GIL is released while it builds.
    """
    args = _build_args(ratio, lods, poses, threads, target_tris, placement, combine, weights, memory_budget_mb,
                       streamable)
    report_path = "" if isinstance(report, bool) else os.fspath(report)
    d = _skelpm.build(os.fspath(input), os.fspath(output), args, report_path=report_path,
                      keep_report=report is not False)
    return BuildResult(**d)


class ProgressiveMesh:
    """An opened container: the model's levels, one cursor over every domain.

    ``levels`` is the finest model level (every domain's vertex splits merged into one order,
    as pmbuild and pmview count them; 0 is the coarsest); ``errors[l]`` the world-space error
    omitted at level l (non-increasing; 0 past the last); ``triangle_counts[l]`` the model's
    triangles there. :meth:`set_level` moves every domain's cursor; ``indices``, ``positions``,
    ``normals``, ``uvs``, ``joints`` and ``weights`` are then the level's mesh. With one domain
    they are read-only numpy views of the model's memory (no copy; ``indices`` follows the
    level, so copy it to keep one); with several they are concatenated copies, the indices
    offset into the concatenated vertices, and ``joints`` index each domain's own skin: use
    ``domains`` (:class:`Domain`) for per-skin data. Opens at the finest level.
    """

    def __init__(self, model: "_skelpm.Model"):
        self._m = model

    def __repr__(self) -> str:
        return (f"<skelpm.ProgressiveMesh {self.path!r}: {len(self.domains)} domain(s), level {self.level} of "
                f"{self.levels}, {self.triangles} triangles>")

    path = property(lambda self: self._m.path, doc="the file it was opened from")
    levels = property(lambda self: self._m.levels, doc="the finest model level (levels 0 .. levels)")
    level = property(lambda self: self._m.level, doc="the current model level")
    triangles = property(lambda self: self._m.triangles, doc="live triangles at the current level")
    errors = property(lambda self: self._m.errors,
                      doc="(levels,) float32: the error omitted at each model level, world units")
    triangle_counts = property(lambda self: self._m.triangle_counts,
                               doc="(levels + 1,) int64: the model's triangles at each level")
    domains = property(lambda self: self._m.domains, doc="list of Domain: per skin (or static mesh)")
    clips = property(lambda self: self._m.clips, doc="the animation clips' names")
    skins = property(lambda self: self._m.skins, doc="list of {'name', 'joints': joint node names}")

    def set_level(self, level: int) -> None:
        """Moves every domain to model level ``level`` (0 .. levels). IndexError past them."""
        self._m.set_level(int(level))

    def level_with_fraction(self, fraction: float) -> int:
        """The smallest level with at least ``fraction`` of the finest triangle count."""
        return self._m.level_with_fraction(float(fraction))

    def level_with_triangles(self, triangles: int) -> int:
        """The smallest level with at least ``triangles`` triangles (``levels`` if the finest has fewer)."""
        return self._m.level_with_triangles(int(triangles))

    def select_level(self, distance: float, tau_px: float = 1.0,
                     viewport: Union[float, Sequence[float]] = 720.0, fovy: float = math.pi / 4,
                     current: Optional[int] = None) -> int:
        """The coarsest model level whose omitted error projects at or under ``tau_px`` pixels.

        ``distance``: camera to model, world units; ``viewport``: its height in pixels, or
        (width, height); ``fovy``: vertical field of view, radians. With ``current`` (the level
        shown now) the choice has the runtime's hysteresis: it only coarsens once the error
        projects under 0.7 * tau_px. It does not change the level: call :meth:`set_level`.
        """
        height = viewport[-1] if isinstance(viewport, (tuple, list)) else viewport
        return self._m.select_level(float(distance), float(tau_px), float(height), float(fovy), current)

    def _merged(self, name: str) -> Optional[np.ndarray]:
        parts = [getattr(d, name) for d in self._m.domains]
        if len(parts) == 1:
            return parts[0]
        if any(p is None for p in parts):
            # Static and skinned domains mixed: a static domain has no joints/weights; pad with zeros.
            width = max((p.shape[1] for p in parts if p is not None), default=0)
            if width == 0:
                return None
            dtype = next(p.dtype for p in parts if p is not None)
            parts = [p if p is not None else np.zeros((len(d.positions), width), dtype)
                     for p, d in zip(parts, self._m.domains)]
        width = max(p.shape[1] for p in parts)
        parts = [p if p.shape[1] == width else np.pad(p, ((0, 0), (0, width - p.shape[1]))) for p in parts]
        return np.concatenate(parts)

    @property
    def indices(self) -> np.ndarray:
        """(triangles, 3) uint32: the current level's triangles, indexing ``positions``."""
        domains = self._m.domains
        if len(domains) == 1:
            return domains[0].indices
        out, base = [], 0
        for d in domains:
            out.append(d.indices + np.uint32(base))
            base += len(d.positions)
        return np.concatenate(out)

    positions = property(lambda self: self._merged("positions"), doc="(vertices, 3) float32")
    normals = property(lambda self: self._merged("normals"), doc="(vertices, 3) float32 or None")
    uvs = property(lambda self: self._merged("uvs"), doc="(vertices, 2) float32 or None")
    joints = property(lambda self: self._merged("joints"), doc="(vertices, 4 * sets) uint16 or None")
    weights = property(lambda self: self._merged("weights"), doc="(vertices, 4 * sets) float32 or None")


def open(path: PathLike, memory_budget_mb: int = 4096) -> ProgressiveMesh:
    """Opens a progressive-mesh container (what :func:`build` writes without ``ratio``).

    The file passes the container's validation (every count and index checked) and the memory
    budget, as pmview and pmeval read it. Raises :class:`Error` for a damaged file or a plain
    glTF without the extension. The GIL is released while it reads.
    """
    return ProgressiveMesh(_skelpm.open(os.fspath(path), int(memory_budget_mb)))


def evaluate(original: PathLike, lod: PathLike, *, levels: Optional[Sequence[int]] = None,
             tris: Optional[Sequence[int]] = None, ratios: Optional[Sequence[float]] = None, frames: int = 10,
             random: int = 0, samples: int = 20000, bind_only: bool = False, threads: int = 0) -> Dict[str, Any]:
    """pmeval's figures for ``lod`` (a container or any skinned glTF) against ``original``, as a dict.

    The same dict ``pmeval ORIGINAL LOD --json`` writes: per scored level its triangles, the
    bind pose's error and the held-out frames' (and random poses') mean and max of Eq. 3,
    RMS/B and Hausdorff/B, per pose too. For a container, at most one of ``levels`` (model
    levels), ``tris`` (levels with at least N triangles) and ``ratios`` (fractions; default
    1, 0.5, 0.25, 0.1, 0.05) picks the levels. Raises :class:`Error` with pmeval's message; the
    GIL is released while it samples.
    """
    given = [x for x in (levels, tris, ratios) if x is not None]
    if len(given) > 1:
        raise ValueError("levels, tris and ratios exclude each other")
    return _skelpm.evaluate(os.fspath(original), os.fspath(lod), levels=[int(x) for x in levels or []],
                            tris=[float(x) for x in tris or []], ratios=[float(x) for x in ratios or []],
                            frames=int(frames), random=int(random), samples=int(samples),
                            bind_only=bool(bind_only), threads=int(threads))
